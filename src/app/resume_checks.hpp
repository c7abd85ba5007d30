#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "algorithm.hpp"
#include "runlog.hpp"

namespace evowalk {

// The checks a resume makes of the log it continues from, beyond what restore() sees; each
// throws InputError naming what is wrong.

// Each filled cell of the archive at the end of `state` (island `island`'s after generation g)
// must hold the fitness the log gives the individual it names, bit for bit: the archive is
// rebuilt from the changes of every generation, and a damaged change of an earlier generation
// shows here, where replaying the step from generation g - 1 cannot see it.
void check_archive_elites(const std::string& path, std::int64_t g, int island,
                          const std::vector<double>& state, const Algorithm& algorithm);

// Refuses a generation to resume from whose genomes are not all there (a log under
// log.genomes = "elites" whose latest/ does not hold it).
void require_whole(const std::string& path, const GenerationRecord& record);

// Refuses a generation to resume from whose algorithm state, or the state before it that checks
// it, the log no longer holds (log.state = "latest" keeps the three latest).
void require_states(const std::string& path, std::int64_t g);

}  // namespace evowalk
