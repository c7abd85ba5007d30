#include "provenance.hpp"

#include <omp.h>
#include <unistd.h>

#include <fmt/format.h>
#include <toml++/toml.h>
#include <Eigen/Core>
#include <algorithm>
#include <cstring>
#include <ctime>
#include <nlohmann/json.hpp>

#include "runlog.hpp"
#include "walker.hpp"

namespace evowalk {

// Each rank gives its host name with its NUL; the first rank on each host names it.
std::vector<std::string> hosts_of(Transport& transport) {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  std::vector<unsigned char> name(host, host + std::strlen(host) + 1);  // each ends with its NUL
  const std::vector<unsigned char> all = transport.allgather(name);
  std::vector<std::string> hosts;
  for (auto at = all.begin(); at != all.end();) {
    const auto end = std::find(at, all.end(), '\0');
    std::string next(at, end);
    if (std::find(hosts.begin(), hosts.end(), next) == hosts.end()) hosts.push_back(next);
    at = end == all.end() ? end : end + 1;
  }
  return hosts;
}

std::string provenance_json(const std::string& command_line, int threads, int ranks,
                            const std::vector<std::string>& hosts) {
  char start[64];
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  std::strftime(start, sizeof start, "%Y-%m-%dT%H:%M:%SZ", &utc);
  const nlohmann::ordered_json libraries = {
      {"bullet", bullet_version()},
      {"bullet_double_precision", bullet_double_precision()},
      {"hdf5", hdf5_version()},
      {"eigen",
       fmt::format("{}.{}.{}", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION)},
      {"tomlplusplus", fmt::format("{}.{}.{}", TOML_LIB_MAJOR, TOML_LIB_MINOR, TOML_LIB_PATCH)},
      {"openmp", _OPENMP}};
  const nlohmann::ordered_json provenance = {{"hosts", hosts},
                                             {"ranks", ranks},
                                             {"threads", threads},
                                             {"command_line", command_line},
                                             {"start_time", start},
                                             {"evowalk_version", EVOWALK_VERSION},
                                             {"git_commit", EVOWALK_GIT_COMMIT},
                                             {"libraries", libraries}};
  return provenance.dump();
}

}  // namespace evowalk
