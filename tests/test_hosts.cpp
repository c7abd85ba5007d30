// Two hosts on this machine (`ctest -L hosts`): two network namespaces joined by a veth pair,
// each with its own address and host name, and Open MPI launched across them by
// tests/hosts/two-hosts (TCP between the hosts, shared memory within each). On 2 hosts x 2 ranks
// a run and a sweep give the bits of one process, a rank killed on the other host ends the job
// and the run resumes, SIGUSR1 to mpirun stops every rank on both hosts resumably, and the sweep's
// points are shared between the hosts, with or without a count the ranks share. Each test makes its
// own hosts and removes them at the end, also when it fails; hosts a crashed test left behind are
// removed by the next.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "runlog.hpp"
#include "test_jobs.hpp"
#include "test_logs.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using evowalk::testing::contains;
using evowalk::testing::evowalk_command;
using evowalk::testing::expect_same_run;
using evowalk::testing::generations_in;
using evowalk::testing::kIslandJob;
using evowalk::testing::kSweep;
using evowalk::testing::Outcome;
using evowalk::testing::Process;
using evowalk::testing::read_all;
using evowalk::testing::run_command;
using evowalk::testing::run_evowalk;
using evowalk::testing::ScratchDir;

const std::string kTwoHosts = EVOWALK_SOURCE_DIR "/tests/hosts/two-hosts";

// The tag of this process's hosts: "ewh" and the process id (interface names hold 15 bytes).
std::string tag_of(pid_t pid) { return "ewh" + std::to_string(pid); }

// Removes the hosts of test processes that are gone (a test that crashed never removed its own).
void remove_stale_hosts() {
  const Outcome list = run_command("ip netns list");
  std::set<std::string> stale;
  std::size_t at = 0;
  while ((at = list.output.find("ewh", at)) != std::string::npos) {
    const std::size_t end = list.output.find_first_not_of("0123456789", at + 3);
    const std::string digits = list.output.substr(at + 3, end - at - 3);
    at = end;
    if (digits.empty()) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    if (pid != ::getpid() && ::kill(pid, 0) != 0) stale.insert(tag_of(pid));
  }
  for (const std::string& tag : stale) run_command(kTwoHosts + " down " + tag);
}

// Two hosts for one test, made by the constructor and removed by the destructor. A machine
// where they cannot be made (not root, no network namespaces) skips the test.
class TwoHosts : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
    remove_stale_hosts();
    run_command(kTwoHosts + " down " + tag_);
    const Outcome up = run_command(kTwoHosts + " up " + tag_);
    if (up.code != 0) GTEST_SKIP() << "cannot make two hosts here: " << up.output;
    made_ = true;
  }
  void TearDown() override {
    if (made_) {
      const Outcome down = run_command(kTwoHosts + " down " + tag_);
      EXPECT_EQ(down.code, 0) << down.output;
      EXPECT_FALSE(contains(run_command("ip netns list").output, tag_ + "-")) << "hosts left";
    }
  }

  // The launcher of `evowalk ARGS` on 2 x `per_host` ranks, `per_host` on each host, one thread
  // each; exec'd, so that mpirun leads the session (a signal to the Process reaches it). As
  // mpiexec() does, it turns leak checking off in the sanitizer build (Open MPI's plugins are
  // unloaded with memory still held).
  std::string across_hosts(int per_host, const std::string& mpirun_options = "") const {
    return "exec " + kTwoHosts + " mpirun " + tag_ + " " + std::to_string(per_host) + " " +
           mpirun_options +
           " env OMP_NUM_THREADS=1 ASAN_OPTIONS=\"${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0\"";
  }

  // The host names the log at `path` was written from (its provenance).
  static std::set<std::string> hosts_of(const std::string& path) {
    const auto provenance = nlohmann::json::parse(evowalk::read_run_info(path).provenance_json);
    return provenance.at("hosts").get<std::set<std::string>>();
  }

  const std::string tag_ = tag_of(::getpid());
  bool made_ = false;
};

// The islands job on 4 islands, one for each rank.
const std::string kIslandSettings = " --set islands.count=4";

TEST_F(TwoHosts, ARunGivesTheBitsOfOneProcess) {
  ScratchDir dir;
  const std::string job =
      dir.file("isl.toml", kIslandJob) + kIslandSettings + " --set run.generations=12";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("one")).code, 0);
  const Outcome o =
      run_evowalk("run " + job + " --quiet --out " + dir.path("two"), across_hosts(2), 600);
  ASSERT_EQ(o.code, 0) << o.output;
  const std::string log = dir.path("two/isl/run.h5");
  expect_same_run(read_all(dir.path("one/isl/run.h5")), read_all(log));
  EXPECT_EQ(hosts_of(log), (std::set<std::string>{"hosta", "hostb"}));
}

// Each of the 4 groups of one rank takes its points: every point gets the bits it gets in one
// process, and both hosts run points. With Debian's Open MPI as it comes, no one-sided component
// reaches across the hosts: the groups take the points in turn, and rank 0 says so. With its
// one-sided component for TCP turned on, they share the count on rank 0 (on hosta).
class SweepAcrossHosts : public TwoHosts, public ::testing::WithParamInterface<bool> {};

TEST_P(SweepAcrossHosts, GivesTheBitsOfOneProcessAndBothHostsRunPoints) {
  const bool shared = GetParam();
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep) + " --set sweep.repeats=4";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("one")).code, 0);
  const std::string summary = dir.path("summary.json");
  const Outcome o = run_evowalk("run " + job + " --quiet --set sweep.ranks_per_run=1 --out " +
                                    dir.path("two") + " --summary-json " + summary,
                                across_hosts(2, shared ? "--mca osc pt2pt,sm,rdma" : ""), 600);
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_EQ(contains(o.output, "take the sweep's points in turn"), !shared) << o.output;
  const auto queue = nlohmann::json::parse(std::ifstream(summary)).at("queue");
  EXPECT_EQ(queue.at("shared").get<bool>(), shared);
  EXPECT_GE(queue.at("takes").get<int>(), 8 + 4);  // every point, and each group's last look
  std::map<std::string, int> points_on;
  int points = 0;
  for (const auto& entry : fs::directory_iterator(dir.path("one/sw"))) {
    if (!entry.is_directory()) continue;
    const std::string point = entry.path().filename().string();
    SCOPED_TRACE(point);
    ++points;
    const std::string log = dir.path("two/sw/" + point + "/run.h5");
    expect_same_run(read_all(entry.path().string() + "/run.h5"), read_all(log));
    for (const std::string& host : hosts_of(log)) ++points_on[host];
  }
  EXPECT_EQ(points, 8);
  EXPECT_GT(points_on["hosta"], 0);
  EXPECT_GT(points_on["hostb"], 0);
  EXPECT_EQ(points_on["hosta"] + points_on["hostb"], points) << "a point ran on both hosts";
}

INSTANTIATE_TEST_SUITE_P(Queue, SweepAcrossHosts, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& param) {
                           return std::string(param.param ? "SharedCount" : "InTurn");
                         });

// The process of rank `rank` among the session `sid` on the host of namespace `ns`, or -1.
pid_t rank_pid_on(pid_t sid, int rank, const std::string& ns) {
  const pid_t pid = evowalk::testing::rank_pid(sid, rank);
  if (pid <= 0) return -1;
  const Outcome pids = run_command("ip netns pids " + ns);
  const std::string line = std::to_string(pid) + "\n";
  return contains("\n" + pids.output, "\n" + line) ? pid : -1;
}

// kill -9 of a rank on hostb, where rank 0 does not run: mpirun ends the whole job on both hosts
// (no rank waits forever for it), and the run resumed on the two hosts ends with the bits of an
// uninterrupted run in one process.
TEST_F(TwoHosts, ARankKilledOnTheOtherHostEndsTheJobAndTheRunResumes) {
  ScratchDir dir;
  const std::string job =
      dir.file("isl.toml", kIslandJob) + kIslandSettings + " --set run.generations=16";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("one")).code, 0);
  const std::string log = dir.path("two/isl/run.h5");
  Process run(
      {evowalk_command("run " + job + " --quiet --out " + dir.path("two"), across_hosts(2))});
  ASSERT_TRUE(evowalk::testing::wait_until([&] { return generations_in(log) >= 2; }, 300))
      << run.output();
  const pid_t rank3 = rank_pid_on(run.pid(), 3, tag_ + "-b");
  ASSERT_GT(rank3, 0) << "rank 3 is not on hostb";
  ::kill(rank3, SIGKILL);
  const Outcome killed = run.wait(60);
  EXPECT_NE(killed.code, 0) << killed.output;
  EXPECT_NE(killed.code, evowalk::testing::kTimedOut) << "mpirun hung after a rank died";
  EXPECT_EQ(evowalk::testing::session_members(run.pid()).size(), 0u) << "processes left";
  const std::int64_t logged = generations_in(log);
  ASSERT_LT(logged, 16);
  const Outcome resumed =
      run_evowalk("run " + job + " --out " + dir.path("two"), across_hosts(2), 600);
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_CONTAINS(resumed.output, evowalk::testing::resumed_line(log, logged));
  expect_same_run(read_all(dir.path("one/isl/run.h5")), read_all(log));
}

// SIGUSR1 to mpirun reaches every rank on both hosts: they finish the generation, rank 0 marks the
// run stopped, and the job exits 0; resumed on the two hosts, it ends with the bits of an
// uninterrupted run in one process.
TEST_F(TwoHosts, SigusrOneToMpirunStopsEveryRankOnBothHostsResumably) {
  ScratchDir dir;
  const std::string job =
      dir.file("isl.toml", kIslandJob) + kIslandSettings + " --set run.generations=20";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("one")).code, 0);
  const std::string log = dir.path("two/isl/run.h5");
  std::int64_t before_signal = 0;
  const Outcome stopped = evowalk::testing::signal_when(
      evowalk_command("run " + job + " --out " + dir.path("two"), across_hosts(2)),
      [&] { return (before_signal = generations_in(log)) >= 3; }, SIGUSR1);
  ASSERT_EQ(stopped.code, 0) << stopped.output;
  EXPECT_CONTAINS(stopped.output, "stopped after");
  const evowalk::RunInfo info = evowalk::read_run_info(log);
  EXPECT_EQ(info.status, "stopped");
  EXPECT_GE(info.generations, before_signal);
  ASSERT_LT(info.generations, 20);
  const Outcome resumed =
      run_evowalk("run " + job + " --out " + dir.path("two"), across_hosts(2), 600);
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_CONTAINS(resumed.output, evowalk::testing::resumed_line(log, info.generations));
  expect_same_run(read_all(dir.path("one/isl/run.h5")), read_all(log));
}

}  // namespace
