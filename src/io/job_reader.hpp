#pragma once

#include <toml++/toml.h>
#include <string>
#include <string_view>
#include <vector>

#include "job.hpp"

// Inside the io layer: the job reader's two halves, which parse_job and the sweep points share.
namespace evowalk {

// Reads every table of a job but [sweep] from the parsed document.
Job read_job(const toml::table& root, std::string_view text, std::string_view source,
             const std::vector<std::string>& overrides);

// Reads [sweep] against the job it varies: every axis must be a key of that job.
SweepConfig read_sweep(const toml::table& sweep, const Job& base, std::string_view source);

}  // namespace evowalk
