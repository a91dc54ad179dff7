#include "worker/ode_world.hpp"

#include <mutex>
#include <stdexcept>

namespace gripfarm {

void ensure_ode_initialised() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (dInitODE2(0) == 0) throw std::runtime_error("ODE failed to initialise");
  });
}

OdeWorld::OdeWorld() {
  ensure_ode_initialised();
  world_ = dWorldCreate();
  contacts_ = dJointGroupCreate(0);
}

OdeWorld::~OdeWorld() {
  dJointGroupDestroy(contacts_);
  dWorldDestroy(world_);  // also destroys the world's bodies and joints
}

}  // namespace gripfarm
