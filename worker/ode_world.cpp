#include "worker/ode_world.hpp"

#include <cstdarg>
#include <mutex>

#include <ode/threading_impl.h>
#include <stdexcept>

namespace gripfarm {

namespace {
thread_local long long solver_warnings = 0;

/// ODE's Dantzig LCP solver reports a degenerate pivot ("LCP internal error, s <= 0") as a
/// message and carries on with that step's best solution (ODE FAQ). Counted, not printed: a
/// farm worker would otherwise write a line per step of some pull-outs.
void count_message(int /*errnum*/, const char* /*msg*/, va_list /*ap*/) { ++solver_warnings; }
}  // namespace

void ensure_ode_initialised() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (dInitODE2(0) == 0) throw std::runtime_error("ODE failed to initialise");
    dSetMessageHandler(count_message);
  });
}

long long ode_solver_warnings() { return solver_warnings; }

OdeWorld::OdeWorld() {
  ensure_ode_initialised();
  world_ = dWorldCreate();
  contacts_ = dJointGroupCreate(0);
  // Every world gets its own single-threaded stepping implementation: by default ODE 0.16 shares
  // one, unlocked, among all worlds, and two threads stepping worlds at once crashed.
  threading_ = dThreadingAllocateSelfThreadedImplementation();
  dWorldSetStepThreadingImplementation(world_, dThreadingImplementationGetFunctions(threading_),
                                       threading_);
}

OdeWorld::~OdeWorld() {
  dJointGroupDestroy(contacts_);
  dWorldDestroy(world_);  // also destroys the world's bodies and joints
  dThreadingImplementationShutdownProcessing(threading_);
  dThreadingFreeImplementation(threading_);
}

}  // namespace gripfarm
