// The fault campaign's cases, end to end through the binary: concurrent launches, a sweep
// relaunched with another job, damaged logs, a full disk, signals at awkward moments, and inputs
// built to crash or hang the job reader. Each must end within seconds in a clear message and its
// documented exit code, with nothing already written lost or changed.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "runlog.hpp"
#include "test_logs.hpp"
#include "test_support.hpp"

namespace {

using evowalk::testing::evowalk_command;
using evowalk::testing::expect_same_run;
using evowalk::testing::generations_in;
using evowalk::testing::kTimedOut;
using evowalk::testing::mpiexec;
using evowalk::testing::Outcome;
using evowalk::testing::Process;
using evowalk::testing::read_all;
using evowalk::testing::read_proc_file;
using evowalk::testing::run_command;
using evowalk::testing::run_evowalk;
using evowalk::testing::ScratchDir;
using evowalk::testing::wait_until;
namespace fs = std::filesystem;

// One island of 8 walkers, episodes of at most 2 s: a generation takes a fraction of a second.
const std::string kJob = R"([run]
name = "f"
seed = 7
generations = 6
fitness_threshold = 2.0

[ga]
population = 8
elitism = 2

[sim]
max_time = 2.0

[parallel]
threads = 1
)";

std::string bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// `evowalk run JOB ARGS...` as a process of its own (no shell: its PID is evowalk's).
std::vector<std::string> run_argv(const std::string& job, const std::vector<std::string>& args) {
  std::vector<std::string> argv = {EVOWALK_BINARY, "run", job};
  argv.insert(argv.end(), args.begin(), args.end());
  return argv;
}

using evowalk::testing::contains;

// --- Two launches on one run or one sweep -------------------------------------------------

TEST(Concurrent, ASecondLaunchOnARunInProgressIsRefusedNamingItsWriter) {
  ScratchDir dir;
  // Long enough that the writer is still at it when it is held still.
  const std::string job = dir.file("f.toml", kJob) + " --set run.generations=30";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  const std::string log = dir.path("out/f/run.h5");
  Process first(run_argv(dir.path("f.toml"),
                         {"--quiet", "--out", dir.path("out"), "--set", "run.generations=30"}));
  ASSERT_TRUE(wait_until([&] { return generations_in(log) >= 1; }, 60));
  // Held still, lock and all, while the others try: however slow they are to start.
  first.signal(SIGSTOP);
  const Outcome second = run_evowalk("run " + job + " --quiet --out " + dir.path("out"), "", 60);
  EXPECT_EQ(second.code, 2) << second.output;
  EXPECT_CONTAINS(second.output, "another evowalk is writing this run: PID " +
                                     std::to_string(first.pid()) + " on host ");
  // Also a second launch that would only resume it, or extend it, or restart it.
  for (const char* more : {" --restart", " --set run.generations=9"}) {
    const Outcome o =
        run_evowalk("run " + job + " --quiet --out " + dir.path("out") + more, "", 60);
    EXPECT_EQ(o.code, 2) << more << o.output;
  }
  first.signal(SIGCONT);
  const Outcome done = first.wait(120);
  ASSERT_EQ(done.code, 0) << done.output;
  expect_same_run(read_all(dir.path("ref/f/run.h5")), read_all(log));
  EXPECT_FALSE(fs::exists(dir.path("out/f/run.lock")));
}

const std::string kSweep = R"([run]
name = "sw"
seed = 5
generations = 4
fitness_threshold = 2.0

[ga]
population = 6
elitism = 1

[sim]
max_time = 2.0

[parallel]
threads = 1

[sweep]
ga.mutation_rate = [0.05, 0.3, 0.6]
repeats = 2
)";

// Points run by a launch, from its lines "point K of N (DIR): complete, ..." (not "complete
// already", not "skipped").
std::vector<std::string> points_run(const std::string& output) {
  std::vector<std::string> dirs;
  std::istringstream lines(output);
  for (std::string line; std::getline(lines, line);) {
    const std::size_t open = line.find(" (");
    const std::size_t close = line.find("): complete, ");
    if (line.rfind("evowalk: point ", 0) == 0 && open != std::string::npos &&
        close != std::string::npos) {
      dirs.push_back(line.substr(open + 2, close - open - 2));
    }
  }
  return dirs;
}

// Two launches of one sweep at once share its points: each point is run by exactly one of them,
// and every point's log is the one a single launch makes.
TEST(Concurrent, TwoLaunchesOfASweepShareItsPointsAndRunEachOnce) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  Process a(run_argv(job, {"--out", dir.path("out")}));
  Process b(run_argv(job, {"--out", dir.path("out")}));
  const Outcome oa = a.wait(300);
  const Outcome ob = b.wait(300);
  ASSERT_EQ(oa.code, 0) << oa.output;
  ASSERT_EQ(ob.code, 0) << ob.output;
  std::vector<std::string> run = points_run(oa.output);
  const std::vector<std::string> by_b = points_run(ob.output);
  run.insert(run.end(), by_b.begin(), by_b.end());
  std::sort(run.begin(), run.end());
  const std::vector<std::string> expected = {
      "mutation_rate=0.05,repeat=0", "mutation_rate=0.05,repeat=1", "mutation_rate=0.3,repeat=0",
      "mutation_rate=0.3,repeat=1",  "mutation_rate=0.6,repeat=0",  "mutation_rate=0.6,repeat=1"};
  EXPECT_EQ(run, expected) << oa.output << "\n---\n" << ob.output;
  for (const auto& point : expected) {
    expect_same_run(read_all(dir.path("ref/sw/" + point + "/run.h5")),
                    read_all(dir.path("out/sw/" + point + "/run.h5")));
  }
  EXPECT_CONTAINS(bytes_of(dir.path("out/sw/manifest.json")), "\"status\": \"complete\"");
  EXPECT_FALSE(contains(bytes_of(dir.path("out/sw/manifest.json")), "\"status\": \"running\""));
}

// --- A sweep relaunched with another job ----------------------------------------------------

// Every file under `root`, with its bytes.
std::map<std::string, std::string> snapshot(const std::string& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (entry.is_regular_file()) files[entry.path().string()] = bytes_of(entry.path().string());
  }
  return files;
}

TEST(SweepChange, ARelaunchWithAnotherJobIsRefusedNamingTheKeysAndChangesNothing) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep);
  const std::string out = " --quiet --out " + dir.path("out");
  ASSERT_EQ(run_evowalk("run " + job + out + " --only-point 5").code, 0);
  const auto before = snapshot(dir.path("out"));
  ASSERT_GE(before.size(), 4u);  // job.toml, set.txt, manifest.json, a log (and manifest.lock)
  const std::vector<std::pair<std::string, std::string>> changes = {
      {" --set run.generations=3 --set sim.max_time=1.5", "keys that differ: sim.max_time"},
      {" --set sweep.repeats=3", "keys that differ: sweep.repeats"},
      {" --set 'sweep.ga.mutation_rate=[0.05, 0.3]'", "keys that differ: sweep.ga.mutation_rate"},
      {" --set ga.elitism=2 --only-point 0", "keys that differ: ga.elitism"},
      {" --restart --set ga.elitism=2", "--restart does not replace a sweep"},
  };
  for (const auto& [change, message] : changes) {
    const Outcome o = run_evowalk("run " + job + out + change);
    EXPECT_EQ(o.code, 2) << change << "\n" << o.output;
    EXPECT_CONTAINS(o.output, dir.path("out/sw") + ": holds a sweep of a different job");
    EXPECT_CONTAINS(o.output, message);
    EXPECT_EQ(snapshot(dir.path("out")), before) << change;
  }
  // Extending its runs is no change of job: the complete point continues, bit for bit as if the
  // sweep had asked for more generations from the start.
  const Outcome more = run_evowalk("run " + job + out + " --set run.generations=6");
  ASSERT_EQ(more.code, 0) << more.output;
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --set run.generations=6 --only-point 5 --out " +
                        dir.path("ref"))
                .code,
            0);
  expect_same_run(read_all(dir.path("ref/sw/mutation_rate=0.6,repeat=1/run.h5")),
                  read_all(dir.path("out/sw/mutation_rate=0.6,repeat=1/run.h5")));
  EXPECT_CONTAINS(bytes_of(dir.path("out/sw/set.txt")), "run.generations=6");
}

// An extension is decided point by point against each point's own log: a launch that extended
// only some points (stopped, or one --only-point) leaves the others to the next one.
TEST(SweepChange, AnExtensionLeftHalfwayGoesOnAtTheNextLaunch) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep);
  const std::string out = " --quiet --out " + dir.path("out");
  ASSERT_EQ(run_evowalk("run " + job + out).code, 0);
  const std::string more = " --set run.generations=6";
  ASSERT_EQ(run_evowalk("run " + job + out + more + " --only-point 0").code, 0);
  const Outcome rest = run_evowalk("run " + job + more + " --out " + dir.path("out"));
  ASSERT_EQ(rest.code, 0) << rest.output;
  EXPECT_CONTAINS(rest.output, "1 point(s) complete already, skipped");
  ASSERT_EQ(run_evowalk("run " + job + more + " --quiet --out " + dir.path("ref")).code, 0);
  for (const char* point : {"mutation_rate=0.05,repeat=0", "mutation_rate=0.3,repeat=1",
                            "mutation_rate=0.6,repeat=1"}) {
    expect_same_run(read_all(dir.path("ref/sw/") + point + "/run.h5"),
                    read_all(dir.path("out/sw/") + point + "/run.h5"));
  }
}

// --- Damaged logs ---------------------------------------------------------------------------

// A log left by a writer killed (kill -9) after at least 3 complete generations: still marked
// open for SWMR writing, which makes HDF5 retry every damaged read.
std::string killed_log(const ScratchDir& dir, const std::string& job) {
  const std::string log = dir.path("k/f/run.h5");
  Process writer(
      run_argv(job, {"--quiet", "--out", dir.path("k"), "--set", "run.generations=500"}));
  EXPECT_TRUE(wait_until([&] { return generations_in(log) >= 3; }, 120));
  writer.signal(SIGKILL);
  writer.wait(30);
  return log;
}

// info, evaluate --from and resume on a damaged copy of a log: none may hang or crash; a refusal
// exits 2 naming the file and leaves it as it was. Returns the exit codes.
std::vector<int> commands_on(const ScratchDir& dir, const std::string& job,
                             const std::string& damaged) {
  const std::string out = dir.path("d");
  fs::remove_all(out);
  fs::create_directories(out + "/f");
  const std::string log = out + "/f/run.h5";
  write_bytes(log, damaged);
  std::vector<int> codes;
  for (const std::string& command :
       {"info " + log, "evaluate --from " + log + " --best",
        "run " + job + " --out " + out + " --set run.generations=500"}) {
    // A resume that goes ahead is stopped (gracefully) once it prints its first progress line
    // ("gen G [N/500]  best ..."): that is, once it has logged a generation, whatever the speed
    // of the machine. A refusal ends by itself.
    Process process({evowalk_command(command, "exec")});
    if (command.rfind("run ", 0) == 0 && process.wait_for_output("/500]", 60)) {
      process.signal(SIGTERM);
    }
    const Outcome o = process.wait(60);
    SCOPED_TRACE(command);
    EXPECT_NE(o.code, kTimedOut) << "hung: " << o.output;
    EXPECT_TRUE(o.code == 0 || o.code == 2) << o.code << " " << o.output;
    if (o.code == 2) {
      EXPECT_CONTAINS(o.output, log);
      EXPECT_EQ(bytes_of(log), damaged) << "a refused log was changed";
    }
    codes.push_back(o.code);
  }
  return codes;
}

TEST(DamagedLog, ATruncatedLogIsRefusedAtOnceAndLeftAsItIs) {
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob);
  const std::string bytes = bytes_of(killed_log(dir, job));
  const std::vector<int> codes = commands_on(dir, job, bytes.substr(0, bytes.size() / 2));
  EXPECT_EQ(codes, (std::vector<int>{2, 2, 2}));
  const Outcome info = run_evowalk("info " + dir.path("d/f/run.h5"));
  EXPECT_CONTAINS(info.output, "the file is truncated");
  const Outcome resume = run_evowalk("run " + job + " --out " + dir.path("d"));
  EXPECT_CONTAINS(resume.output, "cannot be resumed and is left as it is: --restart replaces it");
}

// A flipped bit in the job a log holds (a key this evowalk does not know): the resume refuses the
// log as damaged, naming it, and leaves it as it is; info and evaluate do not read the job's keys.
TEST(DamagedLog, ADamagedJobTextIsRefusedNamingTheLog) {
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob);
  std::string bytes = bytes_of(killed_log(dir, job));
  const std::size_t at = bytes.find("tournament_size = ");
  ASSERT_NE(at, std::string::npos);
  bytes[at + 14] = 'z';  // tournament_sizz
  const std::vector<int> codes = commands_on(dir, job, bytes);
  EXPECT_EQ(codes.back(), 2);
  const Outcome resume = run_evowalk("run " + job + " --out " + dir.path("d"));
  EXPECT_CONTAINS(resume.output, "tournament_sizz: unknown key");
  EXPECT_CONTAINS(resume.output, "cannot be resumed and is left as it is");
}

// A flipped bit in the object header of population/fitness (metadata with a checksum): the read
// fails its checksum, which a SWMR reader retries; bounded, the refusal comes within seconds.
TEST(DamagedLog, ADamagedObjectHeaderIsRefusedWithinSeconds) {
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob);
  const std::string log = killed_log(dir, job);
  haddr_t header = 0;
  {
    const hid_t file = H5Fopen(log.c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    H5O_info_t info{};
    ASSERT_GE(H5Oget_info_by_name2(file, "population/fitness", &info, H5O_INFO_BASIC, H5P_DEFAULT),
              0);
    header = info.addr;
    H5Fclose(file);
  }
  std::string bytes = bytes_of(log);
  ASSERT_LT(header + 24, bytes.size());
  bytes[header + 20] = static_cast<char>(bytes[header + 20] ^ 0x10);
  const std::vector<int> codes = commands_on(dir, job, bytes);
  EXPECT_EQ(codes, (std::vector<int>{0, 2, 2}));  // info reads no population dataset
}

// 32 and then 1 random flipped bits, at seeded positions: every command ends in time with exit
// 0 (the damage missed what it reads) or 2, never hangs, never crashes, never changes a log it
// refuses.
TEST(DamagedLog, RandomFlippedBitsNeverHangOrCrash) {
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob);
  const std::string clean = bytes_of(killed_log(dir, job));
  int refused = 0;
  for (int flips : {32, 1}) {
    for (std::uint32_t seed = 1; seed <= 4; ++seed) {
      SCOPED_TRACE(std::to_string(flips) + " flips, seed " + std::to_string(seed));
      std::mt19937 random(seed);
      std::string bytes = clean;
      for (int k = 0; k < flips; ++k) {
        const std::size_t bit = random() % (bytes.size() * 8);
        bytes[bit / 8] = static_cast<char>(bytes[bit / 8] ^ (1 << (bit % 8)));
      }
      for (int code : commands_on(dir, job, bytes)) refused += code == 2 ? 1 : 0;
    }
  }
  EXPECT_GT(refused, 0);
}

// --- A full disk ------------------------------------------------------------------------------

// Runs `script` in a mount namespace of its own (so its mounts vanish with it); skips the test
// where that is not allowed (no root, no CAP_SYS_ADMIN).
bool private_mounts_work() {
  return run_command("unshare -m sh -c 'mount -t tmpfs -o size=64k tmpfs /mnt'", 30).code == 0;
}

TEST(DiskFull, ARunOnAFullDiskFailsNamingTheLogAndResumesOnceThereIsSpace) {
  if (!private_mounts_work()) GTEST_SKIP() << "needs a private tmpfs mount (root, unshare -m)";
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob) + " --set run.generations=40";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  const std::string disk = dir.path("disk");
  fs::create_directories(disk);
  const std::string e = EVOWALK_BINARY;
  // 40 kB hold the header and a few generations; then the disk is made larger and the same
  // command resumes the run.
  const std::string script =
      "mount -t tmpfs -o size=40k tmpfs " + disk + " && " + e + " run " + job + " --quiet --out " +
      disk + "; echo \"first exit $?\"; " + e + " info " + disk + "/f/run.h5; " + e +
      " info --json " + disk + "/f/run.h5 | grep failure; ls " + disk +
      "/f; mount -o remount,size=4m " + disk + " && " + e + " run " + job + " --quiet --out " +
      disk + "; echo \"second exit $?\"; cp " + disk + "/f/run.h5 " + dir.path("resumed.h5");
  const Outcome o = run_command("unshare -m sh -c '" + script + "'", 300);
  ASSERT_NE(o.code, kTimedOut) << o.output;
  EXPECT_CONTAINS(o.output, "first exit 1");
  EXPECT_CONTAINS(o.output, disk + "/f/run.h5: cannot log generation ");
  EXPECT_CONTAINS(o.output, "No space left on device; free some space");
  EXPECT_FALSE(contains(o.output, ".part")) << o.output;
  // Readable, its writer gone: the failure it could not mark in the log is in its lock file.
  EXPECT_CONTAINS(o.output, "status:       failed at ");
  EXPECT_CONTAINS(o.output, "\"failure\": \"at ");
  EXPECT_CONTAINS(o.output, "cannot log generation ");
  EXPECT_CONTAINS(o.output, "second exit 0");
  expect_same_run(read_all(dir.path("ref/f/run.h5")), read_all(dir.path("resumed.h5")));
}

TEST(DiskFull, NoRoomForTheLogItselfLeavesNothingBehind) {
  if (!private_mounts_work()) GTEST_SKIP() << "needs a private tmpfs mount (root, unshare -m)";
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob);
  const std::string disk = dir.path("disk");
  fs::create_directories(disk);
  const std::string script = "mount -t tmpfs -o size=8k tmpfs " + disk + " && " +
                             std::string(EVOWALK_BINARY) + " run " + job + " --quiet --out " +
                             disk + "; echo \"exit $?\"; ls -A " + disk + "/f";
  const Outcome o = run_command("unshare -m sh -c '" + script + "'", 120);
  EXPECT_CONTAINS(o.output, disk + "/f/run.h5: cannot create the log (No space left on device");
  EXPECT_CONTAINS(o.output, "exit 1");
  EXPECT_FALSE(contains(o.output, "run.h5.part")) << o.output;
}

// A disk with no space at all: not even the lock file can be written. That is a full disk
// (exit 1, "free some space"), not bad input, and the launch leaves nothing behind.
TEST(DiskFull, NoRoomForTheLockFileIsAFullDiskAndLeavesNothingBehind) {
  if (!private_mounts_work()) GTEST_SKIP() << "needs a private tmpfs mount (root, unshare -m)";
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob);
  const std::string disk = dir.path("disk");
  fs::create_directories(disk);
  // The filler takes every byte; then the run, under a directory of its own to make.
  const std::string script =
      "mount -t tmpfs -o size=64k tmpfs " + disk + " && (dd if=/dev/zero of=" + disk +
      "/fill bs=4k 2>/dev/null; true) && " + std::string(EVOWALK_BINARY) + " run " + job +
      " --quiet --out " + disk + "/out; echo \"exit $?\"; ls -A " + disk;
  const Outcome o = run_command("unshare -m sh -c '" + script + "'", 120);
  ASSERT_NE(o.code, kTimedOut) << o.output;
  EXPECT_CONTAINS(o.output, "exit 1");
  EXPECT_CONTAINS(o.output, "No space left on device); free some space");
  EXPECT_FALSE(contains(o.output, "choose a writable directory")) << o.output;
  EXPECT_FALSE(contains(o.output, "\nout\n")) << "the run's directories were left behind\n"
                                              << o.output;
  EXPECT_CONTAINS(o.output, "exit 1\nfill\n");
}

// A sweep on a full disk: the point fails for want of space, and says so (the bookkeeping that
// cannot be written either must not hide it), leaving no half-written file; in a group of ranks
// the failure, seen by the writer alone, ends the whole launch at once instead of hanging it.
TEST(DiskFull, ASweepOnAFullDiskSaysSoAloneOrInAGroupOfRanks) {
  if (!private_mounts_work()) GTEST_SKIP() << "needs a private tmpfs mount (root, unshare -m)";
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep) + " --set run.generations=60";
  for (int ranks : {1, 2}) {
    SCOPED_TRACE(std::to_string(ranks) + " rank(s) per run");
    const std::string disk = dir.path("disk" + std::to_string(ranks));
    fs::create_directories(disk);
    const std::string launch =
        ranks == 1 ? std::string(EVOWALK_BINARY) : mpiexec(2) + " " + std::string(EVOWALK_BINARY);
    const std::string script =
        "mount -t tmpfs -o size=96k tmpfs " + disk + " && OMP_NUM_THREADS=1 " + launch + " run " +
        job + " --quiet --set sweep.ranks_per_run=" + std::to_string(ranks) + " --out " + disk +
        "; echo \"exit $?\"; find " + disk + " -name \"*.part\"";
    const Outcome o = run_command("unshare -m sh -c '" + script + "'", 240);
    ASSERT_NE(o.code, kTimedOut) << o.output;
    EXPECT_CONTAINS(o.output, "No space left on device");
    EXPECT_CONTAINS(o.output, "/run.h5: cannot ");
    EXPECT_CONTAINS(o.output, ranks == 1 ? "exit 1" : "exit ");
    EXPECT_FALSE(contains(o.output, "exit 0")) << o.output;
    EXPECT_FALSE(contains(o.output, ".part\n")) << o.output;
  }
}

// --- Signals ------------------------------------------------------------------------------------

// Every episode runs its full 20 s (no progress rule): a generation takes most of a second.
const std::string kSlowGenerations =
    " --set run.generations=5 --set sim.max_time=20 --set sim.progress_window=0";

// The same command again resumes the run in dir/c, which ends with the bits of dir/ref's.
void expect_resumes_to_the_reference(const std::string& job, const ScratchDir& dir) {
  const Outcome resumed = run_evowalk("run " + job + " --out " + dir.path("c"));
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_CONTAINS(resumed.output, "resuming ");
  expect_same_run(read_all(dir.path("ref/f/run.h5")), read_all(dir.path("c/f/run.h5")));
}

// Ctrl-C once: the run gives up the generation in progress, is marked stopped, exits 0 and
// resumes to the bits of an uninterrupted run.
TEST(Signals, TheFirstCtrlCStopsTheRunResumably) {
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob) + kSlowGenerations;
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  const std::string log = dir.path("c/f/run.h5");
  Process run({"exec " + evowalk_command("run " + job + " --quiet --out " + dir.path("c"))});
  ASSERT_TRUE(wait_until([&] { return generations_in(log) >= 2; }, 60));
  run.signal(SIGINT);
  const Outcome o = run.wait(120);
  EXPECT_EQ(o.code, 0) << o.output;
  EXPECT_CONTAINS(o.output, "Ctrl-C: stopping; a generation still being evaluated is given up");
  EXPECT_CONTAINS(run_evowalk("info " + log).output, "status:       stopped");
  EXPECT_GE(generations_in(log), 2);
  expect_resumes_to_the_reference(job, dir);
}

// A second Ctrl-C aborts at once, while the first stop is still under way, and the run resumes
// from its last complete generation. The first stop is held up for as long as the test needs by
// a rank that cannot answer: rank 1 of two is held still (SIGSTOP), so rank 0, told to stop,
// waits for it to agree.
TEST(Signals, ASecondCtrlCAbortsAStopStillUnderWay) {
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob) + kSlowGenerations;
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  const std::string log = dir.path("c/f/run.h5");
  Process run(
      {mpiexec(2) + " " + EVOWALK_BINARY + " run " + job + " --quiet --out " + dir.path("c")});
  ASSERT_TRUE(wait_until([&] { return generations_in(log) >= 2; }, 120));
  const pid_t rank0 = evowalk::testing::rank_pid(run.pid(), 0);
  const pid_t rank1 = evowalk::testing::rank_pid(run.pid(), 1);
  ASSERT_GT(rank0, 0);
  ASSERT_GT(rank1, 0);
  ::kill(rank1, SIGSTOP);
  ::kill(rank0, SIGINT);
  EXPECT_TRUE(run.wait_for_output("Ctrl-C: stopping", 30));
  // Rank 0 is still there, waiting for rank 1 to agree on the stop.
  EXPECT_EQ(::kill(rank0, 0), 0);
  ::kill(rank0, SIGINT);
  ::kill(rank1, SIGCONT);
  const Outcome o = run.wait(120);
  EXPECT_NE(o.code, 0) << o.output;  // rank 0 ended by the signal, so mpirun ends the job
  EXPECT_CONTAINS(run_evowalk("info " + log).output, "status:       interrupted");
  expect_resumes_to_the_reference(job, dir);
}

// A generation that would take hours (1,000 walkers of an hour of simulated time each, the
// progress rule off): a stop ends the run at once anyway, on one process, on two ranks with the
// signal to one rank alone (the other hears of it), and under mpirun's own forwarding of
// SIGUSR1. The log is stopped, with the generation given up; SIGHUP stops the run like the others.
TEST(Signals, AStopEndsAGenerationOfHoursAtOnce) {
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob) +
                          " --set ga.population=1000 --set sim.max_time=3600 --set "
                          "sim.progress_window=0 --set parallel.threads=2";
  struct Case {
    std::string name;
    int ranks;
    int signal;
    int target;  // -1: the launcher (evowalk, or mpiexec); else that rank
  };
  for (const Case& c : {Case{"SIGTERM", 1, SIGTERM, -1}, Case{"SIGHUP", 1, SIGHUP, -1},
                        Case{"SIGUSR1 to rank 1 of 2", 2, SIGUSR1, 1},
                        Case{"SIGUSR1 to rank 0 of 2", 2, SIGUSR1, 0},
                        Case{"SIGUSR1 to mpiexec", 2, SIGUSR1, -1}}) {
    SCOPED_TRACE(c.name);
    const std::string out = dir.path("o" + std::to_string(c.ranks) + std::to_string(c.signal) +
                                     std::to_string(c.target));
    const std::string command = "run " + job + " --out " + out;
    Process run({c.ranks == 1 ? "exec " + evowalk_command(command)
                              : mpiexec(c.ranks, "exec") + " " + EVOWALK_BINARY + " " + command});
    // The log exists from before generation 0's evaluation starts; a second later it is under way.
    const std::string log = out + "/f/run.h5";
    ASSERT_TRUE(wait_until([&] { return fs::exists(log); }, 120));
    std::this_thread::sleep_for(std::chrono::seconds(1));
    pid_t target = run.pid();
    if (c.target >= 0) target = evowalk::testing::rank_pid(run.pid(), c.target);
    ASSERT_GT(target, 0);
    ::kill(target, c.signal);
    // The generation would take hours: that the run ends within the wait means it did not wait
    // for it.
    const Outcome o = run.wait(120);
    ASSERT_NE(o.code, evowalk::testing::kTimedOut) << o.output;
    EXPECT_EQ(o.code, 0) << o.output;
    EXPECT_CONTAINS(o.output, "generation 0 was being evaluated when the stop came: given up");
    const Outcome info = run_evowalk("info " + log);
    EXPECT_CONTAINS(info.output, "status:       stopped");
    EXPECT_CONTAINS(info.output, "generations:  0");
  }
}

// nohup starts a program with SIGHUP ignored: it keeps ignoring it, and the run completes.
TEST(Signals, ASighupIgnoredAtLaunchStaysIgnored) {
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob);
  const std::string log = dir.path("out/f/run.h5");
  Process run(
      {"trap '' HUP; exec " + evowalk_command("run " + job + " --quiet --out " + dir.path("out"))});
  ASSERT_TRUE(wait_until([&] { return generations_in(log) >= 1; }, 60));
  run.signal(SIGHUP);
  const Outcome o = run.wait(120);
  EXPECT_EQ(o.code, 0) << o.output;
  EXPECT_CONTAINS(run_evowalk("info " + log).output, "status:       complete");
}

// Whether process `pid` has mapped a file whose path holds `name` (/proc/PID/maps).
bool has_mapped(pid_t pid, const std::string& name) {
  return contains(read_proc_file("/proc/" + std::to_string(pid) + "/maps"), name);
}

// A stop signal at any moment after launch, even while the program is still loading its shared
// libraries (tens of milliseconds on a busy machine), is a graceful stop: the run logs its first
// generation (or a later one, if the signal comes late), is marked stopped and exits 0. The
// signals are sent while the loader is mapping the libraries (once HDF5's is there, the others
// still to come), and a little later.
TEST(Signals, AStopSignalWhileTheProgramLoadsStopsTheRunGracefully) {
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob);
  int k = 0;
  for (int signal : {SIGUSR1, SIGTERM}) {
    for (double delay : {0.0, 0.002, 0.01, 0.05}) {
      SCOPED_TRACE(std::to_string(signal) + " after " + std::to_string(delay) + " s");
      std::string name = "e";
      name += std::to_string(k++);
      const std::string out = dir.path(name);
      Process run(run_argv(job, {"--out", out}));
      const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (!has_mapped(run.pid(), "libhdf5") && std::chrono::steady_clock::now() < end) {
      }
      std::this_thread::sleep_for(std::chrono::duration<double>(delay));
      run.signal(signal);
      const Outcome o = run.wait(120);
      EXPECT_EQ(o.code, 0) << o.output;
      // The first generation at the earliest: on a loaded machine the signal may come later.
      EXPECT_CONTAINS(o.output, "evowalk: stopped after ");
      EXPECT_EQ(o.output.find("evowalk: complete"), std::string::npos) << o.output;
      EXPECT_CONTAINS(run_evowalk("info " + out + "/f/run.h5").output, "status:       stopped");
    }
  }
}

// A run started with SIGINT ignored (as a shell starts a background job) keeps ignoring it.
TEST(Signals, ASigintIgnoredAtLaunchStaysIgnored) {
  ScratchDir dir;
  const std::string job = dir.file("f.toml", kJob);
  const std::string log = dir.path("out/f/run.h5");
  Process run(
      {"trap '' INT; exec " + evowalk_command("run " + job + " --quiet --out " + dir.path("out"))});
  ASSERT_TRUE(wait_until([&] { return generations_in(log) >= 1; }, 60));
  run.signal(SIGINT);
  const Outcome o = run.wait(120);
  EXPECT_EQ(o.code, 0) << o.output;
  EXPECT_FALSE(contains(o.output, "Ctrl-C")) << o.output;
  EXPECT_CONTAINS(run_evowalk("info " + log).output, "status:       complete");
}

// --- Damaged algorithm states -------------------------------------------------------------------

// CMA-ES on two islands of a 6-D function, exchanging migrants: no physics, so a run takes a
// fraction of a second, and every state holds a full covariance.
const std::string kCmaesJob = R"([run]
name = "cm"
seed = 11
generations = 6
fitness_threshold = 1e9

[task]
kind = "rastrigin"
dimension = 6

[algorithm]
kind = "cmaes"

[ga]
population = 8
elitism = 0

[islands]
count = 2
interval = 2
migrants = 1
)";

// The row of algorithm/state for generation g and `island`, rewritten by `change`.
void change_state(const std::string& log, hsize_t g, hsize_t island,
                  const std::function<void(std::vector<double>&)>& change) {
  evowalk::testing::change_values(log, "algorithm/state", {g, island, 0}, change);
}

// Rewrites every island's name in algorithm/name (fixed-length strings) to `name`.
void rename_algorithms(const std::string& log, const std::string& name) {
  const hid_t file = H5Fopen(log.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0) << log;
  const hid_t dset = H5Dopen2(file, "algorithm/name", H5P_DEFAULT);
  const hid_t type = H5Dget_type(dset);
  const hid_t space = H5Dget_space(dset);
  const std::size_t size = H5Tget_size(type);
  const auto n = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
  ASSERT_LE(name.size(), size);
  std::string packed(n * size, '\0');
  for (std::size_t i = 0; i < n; ++i) packed.replace(i * size, name.size(), name);
  EXPECT_GE(H5Dwrite(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, packed.data()), 0);
  H5Sclose(space);
  H5Tclose(type);
  H5Dclose(dset);
  H5Fclose(file);
}

// One damage to the last logged state of island 0, and what the refusal must say.
struct StateDamage {
  std::string name;
  std::function<void(const std::string& log, int genes)> apply;
  std::string problem;
};

// The state's layout (Cmaes::state): mean (n), sigma, p_sigma (n), p_c (n), C, update count.
std::vector<StateDamage> cmaes_damages(hsize_t last, bool separable) {
  const auto at = [last](const std::string& log,
                         const std::function<void(std::vector<double>&)>& f) {
    change_state(log, last, 0, f);
  };
  const auto c_size = [separable](int n) { return separable ? n : n * (n + 1) / 2; };
  return {
      {"NaN mean",
       [=](const std::string& log, int) {
         at(log, [](std::vector<double>& s) { s[0] = std::nan(""); });
       },
       "its mean is not finite"},
      {"mean of 1e300",
       [=](const std::string& log, int) { at(log, [](std::vector<double>& s) { s[0] = 1e300; }); },
       "its mean leaves the unit box"},
      {"a variance of 1e300",
       [=](const std::string& log, int n) {
         at(log, [n](std::vector<double>& s) { s[3 * n + 1] = 1e300; });
       },
       "its spread sigma sqrt(max C_ii) is"},
      {"a negative step size",
       [=](const std::string& log, int n) {
         at(log, [n](std::vector<double>& s) { s[n] = -s[n]; });
       },
       "its step size is -"},
      {"an update count off by one",
       [=](const std::string& log, int n) {
         at(log, [=](std::vector<double>& s) { s[3 * n + 1 + c_size(n)] += 1; });
       },
       "update"},
      {"an evolution path's sign flipped",
       [=](const std::string& log, int n) {
         at(log, [n](std::vector<double>& s) { s[n + 1] = s[n + 1] == 0 ? 1e-3 : -s[n + 1]; });
       },
       "not the state that generation "},
      {"32 random bit flips",
       [=](const std::string& log, int n) {
         at(log, [=](std::vector<double>& s) {
           std::mt19937 random(5);
           const auto values = static_cast<std::size_t>(3 * n + 2 + c_size(n));
           for (int k = 0; k < 32; ++k) {
             const auto index = random() % values;
             const auto flip = std::uint64_t{1} << (random() % 64);
             s[index] = std::bit_cast<double>(std::bit_cast<std::uint64_t>(s[index]) ^ flip);
           }
         });
       },
       "not "},
      {"algorithm/name rewritten to ga",
       [](const std::string& log, int) { rename_algorithms(log, "ga"); },
       "algorithm/name says the islands run ga, ga, but the log's job runs"},
  };
}

// Every kind of damage to a logged CMA-ES state (full, separable and with IPOP restarts) is
// refused when the run would resume from it, with exit 2, naming the file, the island and the
// generation, and the log is left byte for byte as it was; the undamaged log resumes.
TEST(DamagedState, EveryDamageToACmaesStateIsRefusedAndTheLogKept) {
  ScratchDir dir;
  const std::string job = dir.file("cm.toml", kCmaesJob);
  for (const std::string variant : {"", " --set cmaes.separable=true", " --set cmaes.restarts=2"}) {
    SCOPED_TRACE("variant:" + variant);
    const std::string ref = dir.path("ref");
    fs::remove_all(ref);
    ASSERT_EQ(run_evowalk("run " + job + variant + " --quiet --out " + ref).code, 0);
    const bool separable = variant.find("separable") != std::string::npos;
    for (const StateDamage& damage : cmaes_damages(5, separable)) {
      SCOPED_TRACE(damage.name);
      const std::string out = dir.path("d");
      fs::remove_all(out);
      fs::copy(ref, out, fs::copy_options::recursive);
      const std::string log = out + "/cm/run.h5";
      damage.apply(log, 6);
      const std::string damaged = bytes_of(log);
      const Outcome o = run_evowalk("run " + job + variant + " --quiet --out " + out +
                                    " --set run.generations=9");
      EXPECT_EQ(o.code, 2) << o.output;
      EXPECT_CONTAINS(o.output, log + ": ");
      if (damage.name.find("algorithm/name") == std::string::npos) {
        EXPECT_CONTAINS(o.output, "algorithm/state of island 0 in generation 5: ");
      }
      EXPECT_CONTAINS(o.output, damage.problem);
      EXPECT_CONTAINS(o.output, "cannot be resumed and is left as it is");
      EXPECT_FALSE(contains(o.output, "check failed")) << o.output;
      EXPECT_EQ(bytes_of(log), damaged) << "a refused log was changed";
    }
    const Outcome extended =
        run_evowalk("run " + job + variant + " --quiet --out " + ref + " --set run.generations=9");
    EXPECT_EQ(extended.code, 0) << extended.output;
  }
}

// The issue's reproduction: a CMA-ES walker run stopped with Ctrl-C, a NaN written into the
// first value of its last state, and the same command again: a refusal, not an abort.
TEST(DamagedState, ANanMeanOfAStoppedWalkerRunIsRefusedNotAnAbort) {
  ScratchDir dir;
  const std::string job = std::string(EVOWALK_SOURCE_DIR) + "/jobs/sine.toml";
  const std::vector<std::string> sets = {
      "algorithm.kind=\"cmaes\"", "ga.population=8",   "ga.elitism=0",
      "sim.max_time=2",           "run.generations=8", "run.fitness_threshold=1e9"};
  std::vector<std::string> args = {"--quiet", "--out", dir.path("out")};
  std::string command = "run " + job + " --quiet --out " + dir.path("out");
  for (const std::string& set : sets) {
    args.insert(args.end(), {"--set", set});
    command += " --set '" + set + "'";
  }
  const std::string log = dir.path("out/sine/run.h5");
  Process run(run_argv(job, args));
  ASSERT_TRUE(wait_until([&] { return generations_in(log) >= 4; }, 120));
  run.signal(SIGINT);
  const Outcome stopped = run.wait(120);
  ASSERT_EQ(stopped.code, 0) << stopped.output;
  const std::int64_t logged = generations_in(log);
  ASSERT_GE(logged, 4);
  ASSERT_LT(logged, 200) << "the run ended before the stop";
  change_state(log, static_cast<hsize_t>(logged - 1), 0,
               [](std::vector<double>& s) { s[0] = std::nan(""); });
  const std::string damaged = bytes_of(log);
  const Outcome o = run_evowalk(command);
  EXPECT_EQ(o.code, 2) << o.output;
  EXPECT_CONTAINS(o.output, log + ": algorithm/state of island 0 in generation " +
                                std::to_string(logged - 1) +
                                ": not a CMA-ES state: its mean is not finite");
  EXPECT_EQ(bytes_of(log), damaged);
}

// MAP-Elites on a 4-D sphere over two of its genes: damage to an archive cell is refused.
const std::string kArchiveJob = R"([run]
name = "me"
seed = 4
generations = 6
fitness_threshold = 1e9

[task]
kind = "sphere"
dimension = 4

[algorithm]
kind = "map_elites"

[map_elites]
descriptors = ["x0", "x1"]
bins = [5, 5]

[ga]
population = 10
elitism = 0
)";

// Damage to a change of the archive is refused, in the generation resumed from (which the step
// from the generation before sees) and in an earlier one whose cell no later change overwrote
// (which only the check of each elite against its logged fitness sees).
TEST(DamagedState, DamageToAMapElitesArchiveIsRefusedAndTheLogKept) {
  ScratchDir dir;
  const std::string job = dir.file("me.toml", kArchiveJob);
  const std::string ref = dir.path("ref");
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + ref).code, 0);
  const auto a = read_all(ref + "/me/run.h5");
  const auto generation = values<std::int64_t>(a.at("archive/generation"));
  const auto cell = values<std::int64_t>(a.at("archive/cell"));
  // The first change of generation 5, and the earliest change that is still its cell's last.
  const auto last_row =
      static_cast<hsize_t>(std::find(generation.begin(), generation.end(), 5) - generation.begin());
  ASSERT_LT(last_row, generation.size());
  hsize_t old_row = generation.size();
  for (hsize_t r = 0; r < generation.size() && old_row == generation.size(); ++r) {
    if (std::find(cell.begin() + static_cast<std::ptrdiff_t>(r) + 1, cell.end(), cell[r]) ==
        cell.end()) {
      old_row = r;
    }
  }
  ASSERT_LT(generation[old_row], 5);
  // Cell layout: fitness, generation, index, 2 descriptors, 4 genes.
  const std::vector<std::tuple<std::string, hsize_t, std::function<void(std::vector<double>&)>>>
      damages = {
          {"an elite of a later generation", last_row, [](std::vector<double>& c) { c[1] = 9; }},
          {"descriptors of another cell", last_row,
           [](std::vector<double>& c) { c[3] = c[3] > 0 ? -4.5 : 4.5; }},
          {"the last bit of a fitness", last_row,
           [](std::vector<double>& c) {
             c[0] = std::bit_cast<double>(std::bit_cast<std::uint64_t>(c[0]) ^ 1);
           }},
          {"a genome out of range", last_row, [](std::vector<double>& c) { c[5] = 1e9; }},
          {"the last bit of an older change's fitness", old_row,
           [](std::vector<double>& c) {
             c[0] = std::bit_cast<double>(std::bit_cast<std::uint64_t>(c[0]) ^ 1);
           }},
      };
  for (const auto& [name, row, change] : damages) {
    SCOPED_TRACE(name);
    const std::string out = dir.path("d");
    fs::remove_all(out);
    fs::copy(ref, out, fs::copy_options::recursive);
    const std::string log = out + "/me/run.h5";
    evowalk::testing::change_archive_row(log, row, change);
    const std::string damaged = bytes_of(log);
    const Outcome o =
        run_evowalk("run " + job + " --quiet --out " + out + " --set run.generations=8");
    EXPECT_EQ(o.code, 2) << o.output;
    EXPECT_CONTAINS(o.output, log + ": the archive (archive/) of island 0 in generation 5: ");
    EXPECT_EQ(bytes_of(log), damaged);
  }
}

// No false refusal: a legitimate run resumes from every one of its generations (each launch
// extends the log by one generation, so the state of every generation is checked on resume),
// through IPOP restarts, migrants, separable searches and archives, and ends with the bits of
// the run made in one go.
TEST(DamagedState, ALegitimateRunResumesFromEveryGeneration) {
  ScratchDir dir;
  const std::string cmaes = dir.file("cm.toml", kCmaesJob);
  const std::string archive = dir.file("me.toml", kArchiveJob);
  struct Variant {
    std::string job, name, sets;
    int generations;
  };
  // On 3-D Rastrigin the searches of both islands stall and restart about generation 28.
  const std::string ipop = " --set cmaes.restarts=2 --set task.dimension=3";
  for (const Variant& v :
       {Variant{cmaes, "cm", ipop, 32}, Variant{cmaes, "cm", " --set cmaes.separable=true", 8},
        Variant{archive, "me", "", 8}}) {
    SCOPED_TRACE(v.name + v.sets);
    const std::string whole = dir.path("whole"), steps = dir.path("steps");
    fs::remove_all(whole);
    fs::remove_all(steps);
    const std::string job = v.job + v.sets + " --quiet --set run.generations=";
    ASSERT_EQ(run_evowalk("run " + job + std::to_string(v.generations) + " --out " + whole).code,
              0);
    for (int g = 1; g <= v.generations; ++g) {
      const Outcome o = run_evowalk("run " + job + std::to_string(g) + " --out " + steps);
      ASSERT_EQ(o.code, 0) << "extending to " << g << " generations: " << o.output;
    }
    const auto reference = read_all(whole + "/" + v.name + "/run.h5");
    expect_same_run(reference, read_all(steps + "/" + v.name + "/run.h5"));
    if (v.sets.find("restarts") != std::string::npos) {
      // The restarts really happened: the restart count of island 0's last state is above 0.
      const auto state = evowalk::testing::values<double>(reference.at("algorithm/state"));
      const auto width = reference.at("algorithm/state").dims[2];
      const std::size_t base = 3 * 3 + 2 + 3 * 4 / 2;
      EXPECT_GE(state[(static_cast<std::size_t>(v.generations) - 1) * 2 * width + base], 1);
    }
  }
}

// --- Inputs built to crash or hang the job reader ----------------------------------------------

// `evowalk ARGS` ends within a minute with exit 2 and a message holding `message`.
void expect_refused(const std::string& args, const std::string& message) {
  const Outcome o = run_evowalk(args, "", 60);
  SCOPED_TRACE(args.substr(0, 200));
  EXPECT_NE(o.code, kTimedOut) << "hung";
  EXPECT_EQ(o.code, 2) << o.output.substr(0, 2000);
  EXPECT_CONTAINS(o.output, message);
}

std::string repeated(const std::string& part, int times) {
  std::string out;
  for (int k = 0; k < times; ++k) out += part;
  return out;
}

TEST(HostileInput, DeepNestingIsRefusedBeforeParsing) {
  ScratchDir dir;
  expect_refused("check " + dir.file("key.toml", repeated("a.", 40000) + "a = 1\n"),
                 "key.toml:1:128: a key of more than 64 dotted parts; keys nest at most 64 deep");
  expect_refused("check " + dir.file("table.toml", "[" + repeated("a.", 40000) + "a]\n"),
                 "table.toml:1:129: a key of more than 64 dotted parts");
  expect_refused("check " + dir.file("array.toml", "x = " + repeated("[", 40000) + "\n"),
                 "exceeded maximum nested value depth of 256");
  expect_refused("check " + dir.file("inline.toml", "x = " + repeated("{a=", 40000) + "\n"),
                 "exceeded maximum nested value depth of 256");
  expect_refused("check " + dir.file("k.toml", "[ga]\n") + " --set " + repeated("a.", 100) + "a=1",
                 "--set " + repeated("a.", 30));
  // Dots in values, strings and comments are not key parts.
  std::string rates;
  for (int v = 1; v <= 70; ++v) rates += (v > 1 ? ", " : "") + std::to_string(v / 100.0);
  const Outcome fine = run_evowalk(
      "check " + dir.file("ok.toml", "[run]\nname = \"" + repeated("a.", 40) + "b\"\n# " +
                                         repeated("x.", 100) + "\n[sweep]\nga.mutation_rate = [" +
                                         rates + "]\n"));
  EXPECT_EQ(fine.code, 0) << fine.output;
}

TEST(HostileInput, OversizedFilesAndEndlessDevicesAreRefused) {
  ScratchDir dir;
  expect_refused("check /dev/zero", "/dev/zero: larger than 1048576 bytes (1 MiB)");
  expect_refused("check " + dir.file("big.toml", "# " + std::string(1 << 20, 'x') + "\n"),
                 "larger than 1048576 bytes");
}

TEST(HostileInput, HugeSweepsAreCountedWithoutBuildingThem) {
  ScratchDir dir;
  std::string axes;
  for (const char* key :
       {"ga.mutation_rate", "ga.boost", "ga.boost_below", "ga.mutation_sigma", "fitness.speed_cap",
        "fitness.target_distance", "sim.max_time", "sim.progress_min", "sim.progress_window",
        "walker.body_mass", "walker.head_mass", "walker.upper_leg_mass", "walker.lower_leg_mass",
        "walker.torque_limit", "walker.ground_friction", "walker.leg_friction"}) {
    axes += std::string(key) + " = [";
    for (int v = 0; v < 16; ++v) axes += (v > 0 ? ", " : "") + std::to_string(0.5 + v * 0.01);
    axes += "]\n";
  }
  // 16 axes of 16 values: 2^64 points, which wrapped to 0.
  const std::string huge = dir.file("huge.toml", "[sweep]\n" + axes);
  for (const std::string& command : {"check " + huge + " --count-points", "check " + huge,
                                     "run " + huge + " --out " + dir.path("out")}) {
    expect_refused(command, "x 1 repeat(s) make more than 100000 points");
  }
  EXPECT_FALSE(fs::exists(dir.path("out")));
  expect_refused("check " + dir.file("rep.toml", "[sweep]\nrepeats = 1000000\n"),
                 "1000000 repeat(s) make more than 100000 points");
  // One axis of 20,000 values is fine, and cheap to count and to list.
  std::string values;
  for (int v = 0; v < 20000; ++v) values += (v > 0 ? ", " : "") + std::to_string(v / 20000.0);
  const std::string wide = dir.file("wide.toml", "[sweep]\nga.mutation_rate = [" + values + "]\n");
  const Outcome count = run_evowalk("check " + wide + " --count-points", "", 60);
  EXPECT_EQ(count.output, "20000\n");
  const Outcome list = run_evowalk("check " + wide, "", 60);
  EXPECT_EQ(list.code, 0);
  EXPECT_CONTAINS(list.output, "point 19999: mutation_rate=0.99995,repeat=0");
}

TEST(HostileInput, SizesBeyondMemoryAreRefusedSayingWhatIsTooLarge) {
  ScratchDir dir;
  const std::string job = dir.file("j.toml", kJob);
  expect_refused("check " + job + " --set ga.population=10000000",
                 "ga.population: expected an integer in [2, 1000000], got 10000000");
  expect_refused("check " + job + " --set ga.population=2000 --set islands.count=1000",
                 "islands.count: 1000 islands of ga.population = 2000 make 2000000 walkers per "
                 "generation; at most 1000000");
}

TEST(HostileInput, ControlCharactersAreRefusedInNamesAndShownEscaped) {
  ScratchDir dir;
  const std::vector<std::pair<std::string, std::string>> names = {
      {"a\\u0000b", "a\\x00b"}, {"a\\u001bb", "a\\x1bb"}, {"a\\nb", "a\\nb"},
      {"a\\tb", "a\\tb"},       {"a\\u007fb", "a\\x7fb"}, {"../up", "../up"}};
  for (const auto& [toml, shown] : names) {
    const std::string job = dir.file("n.toml", "[run]\nname = \"" + toml + "\"\n");
    // The whole message arrives: a NUL no longer cuts it before the name.
    expect_refused("check " + job, "run.name: must be a plain directory name");
    expect_refused("run " + job + " --out " + dir.path("out"), "got \"" + shown + "\"");
  }
  expect_refused("check " + dir.file("o.toml", "[run]\noutput = \"x\\u001by\"\n"),
                 "run.output: must not contain control characters, got \"x\\x1by\"");
  EXPECT_FALSE(fs::exists(dir.path("out")));
}

TEST(HostileInput, AnEmptyOutOrAnUnwritableOneIsBadInputNamingIt) {
  ScratchDir dir;
  const std::string job = dir.file("j.toml", kJob);
  expect_refused("run " + job + " --out ''", "--out: expected a directory, got an empty string");
  // Even root cannot make a directory under a regular file.
  expect_refused("run " + job + " --out " + job + "/below",
                 "cannot create the run directory (Not a directory); choose a writable "
                 "directory (--out " +
                     job + "/below)");
}

// --- The test harness itself ---------------------------------------------------------------------

// Whether any process runs with `marker` in its command line.
bool any_process_with(const std::string& marker) {
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string cmdline = read_proc_file((entry.path() / "cmdline").string());
    if (contains(cmdline, marker)) return true;
  }
  return false;
}

// A command that hangs, and starts processes in other process groups (as mpiexec does with its
// ranks), is killed with its whole session at its deadline: CTest never waits on it.
TEST(Harness, AHungCommandIsKilledWithEverythingItStarted) {
  const Outcome shell = run_command(
      "sleep 301.25 & perl -e 'setpgrp(0, 0); exec @ARGV' sleep 301.5 & sleep 301.75", 1);
  EXPECT_EQ(shell.code, kTimedOut);
  EXPECT_CONTAINS(shell.output, "timed out after 1 s");
  for (const char* marker : {"301.25", "301.5", "301.75"}) {
    EXPECT_FALSE(any_process_with(marker)) << marker;
  }
  const Outcome mpi = run_command(mpiexec(2) + " sleep 302.5", 5);
  EXPECT_EQ(mpi.code, kTimedOut);
  EXPECT_TRUE(wait_until([] { return !any_process_with("302.5"); }, 5));
}

// A command that ends normally leaves nothing behind either: what it left running in the
// background is killed when it ends.
TEST(Harness, WhatACommandLeavesRunningIsKilledWhenItEnds) {
  const Outcome o = run_command("(sleep 303.5 >/dev/null 2>&1 &); echo done", 30);
  EXPECT_EQ(o.code, 0);
  EXPECT_EQ(o.output, "done\n");
  EXPECT_FALSE(any_process_with("303.5"));
}

}  // namespace
