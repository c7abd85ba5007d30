#pragma once

#include <string>
#include <string_view>

#include "episode.hpp"

namespace evowalk {

// A job file as read: the evaluation settings it resolves to and its text.
struct Job {
  std::string path;
  std::string text;
  EvalSettings eval;
};

// Reads and validates a job file. Every key has a default; unknown keys, wrong types and
// out-of-range or inconsistent values throw InputError naming file, line, key and expectation.
Job load_job(const std::string& path);

// Same, from TOML text; `source` names it in error messages.
Job parse_job(std::string_view text, std::string_view source);

}  // namespace evowalk
