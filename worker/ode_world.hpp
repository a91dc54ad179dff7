#pragma once
// RAII ownership of ODE worlds and joint groups, and ODE's one-time library initialisation.

#include <ode/ode.h>

namespace gripfarm {

/// Initialises ODE once per process (thread-safe, never torn down: ODE keeps global state).
void ensure_ode_initialised();

/// How many solver messages ODE has reported on this thread (see ode_world.cpp).
long long ode_solver_warnings();

class OdeWorld {
 public:
  OdeWorld();
  ~OdeWorld();
  OdeWorld(const OdeWorld&) = delete;
  OdeWorld& operator=(const OdeWorld&) = delete;
  dWorldID id() const { return world_; }
  dJointGroupID contacts() const { return contacts_; }

 private:
  dWorldID world_{nullptr};
  dJointGroupID contacts_{nullptr};
  dThreadingImplementationID threading_{nullptr};
};

}  // namespace gripfarm
