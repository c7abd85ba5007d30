#pragma once

#include <string>
#include <vector>

#include "transport.hpp"

namespace evowalk {

// The host name of every rank's node, each once, in the order of the first rank on it
// (collective).
std::vector<std::string> hosts_of(Transport& transport);

// The log's provenance record (JSON): the hosts, ranks and threads, the command line, the start
// time, evowalk's version and commit, and the libraries' versions.
std::string provenance_json(const std::string& command_line, int threads, int ranks,
                            const std::vector<std::string>& hosts);

}  // namespace evowalk
