#include "coordinator/run/journal_line.hpp"

#include <cstdint>
#include <cstring>

#include "common/eval_result.hpp"
#include "coordinator/run/crc32c.hpp"

namespace gripfarm::journal_line {

namespace {
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
}  // namespace

std::string line_crc(std::string_view run_id, std::string_view body) {
  thread_local std::string last_run_id;
  thread_local std::uint32_t run_id_crc = crc32c(std::string_view());
  if (run_id != last_run_id) {
    last_run_id = run_id;
    run_id_crc = crc32c(run_id);
  }
  return crc32c_hex(crc32c(body, run_id_crc));
}

bool has_holding_figures(const EvalResult& e) {
  return e.simulated || e.holds_2d ||
         !same_bits(e.thesis_fitness, default_thesis_fitness(e.penalised, e.fitness)) ||
         !same_bits(e.f_hold_n, 0.0) || !same_bits(e.safety_factor, 0.0);
}

}  // namespace gripfarm::journal_line
