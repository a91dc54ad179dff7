#pragma once
// The journal's durability policy (`--sync`, docs/journal.md "Durability"): at which moments the
// coordinator waits for fdatasync, i.e. how much of a run a power cut may cost. Killing the
// process (SIGKILL, a crash) loses nothing the coordinator acted on under every policy: that
// only needs the lines in the kernel, which the loop's one write per turn gives.

#include <array>
#include <optional>
#include <string_view>

namespace gripfarm {

enum class JournalSync {
  kGeneration,  ///< at every generation's end and before every checkpoint (the default)
  kCheckpoint,  ///< only before every checkpoint (--checkpoint-s) and when the run ends
  kNone,        ///< only when the run ends: the kernel writes back when it likes
};

/// The moments a sync may be asked for, in the order the policies above drop them.
enum class SyncPoint { kGenerationEnd, kCheckpoint };

/// Whether `policy` makes the journal durable at `point`.
constexpr bool syncs_at(JournalSync policy, SyncPoint point) {
  switch (policy) {
    case JournalSync::kGeneration: return true;
    case JournalSync::kCheckpoint: return point == SyncPoint::kCheckpoint;
    case JournalSync::kNone: return false;
  }
  return true;
}

struct JournalSyncName {
  std::string_view name;
  JournalSync policy;
};
/// `--sync`'s values.
inline constexpr std::array<JournalSyncName, 3> kJournalSyncNames{{
    {"generation", JournalSync::kGeneration},
    {"checkpoint", JournalSync::kCheckpoint},
    {"none", JournalSync::kNone},
}};

constexpr std::string_view journal_sync_name(JournalSync policy) {
  for (const auto& n : kJournalSyncNames)
    if (n.policy == policy) return n.name;
  return "generation";
}

constexpr std::optional<JournalSync> journal_sync_from_name(std::string_view name) {
  for (const auto& n : kJournalSyncNames)
    if (n.name == name) return n.policy;
  return std::nullopt;
}

}  // namespace gripfarm
