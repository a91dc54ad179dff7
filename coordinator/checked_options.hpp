#pragma once
// The coordinator's options checked against the scenario before anything is bound or written
// (Coordinator's constructor): a bad option leaves no socket and no run directory behind.

#include <memory>

#include "common/scenario.hpp"
#include "coordinator/broker/dispatcher.hpp"
#include "coordinator/coordinator.hpp"
#include "coordinator/optimizer.hpp"

namespace gripfarm {

/// `options` if what every later step relies on holds: a run directory, an optimiser, --repair
/// only with --resume. Throws std::runtime_error / std::invalid_argument naming the option.
CoordinatorOptions checked(CoordinatorOptions options, const std::unique_ptr<Optimizer>& optimizer);

/// The dispatcher's policy from the options; throws std::invalid_argument for options that do
/// not fit the scenario (deadlines, re-queues, a message limit too small for its first jobs).
DispatchPolicy checked_policy(const Scenario& scenario, const CoordinatorOptions& options);

}  // namespace gripfarm
