// `evowalk adapt` end to end: a real map built by `evowalk run`, adapted to on a damaged walker by
// the real binary, its log read back.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "adapt_log.hpp"
#include "job.hpp"
#include "runlog.hpp"
#include "test_logs.hpp"
#include "test_support.hpp"

namespace evowalk {
namespace {

using testing::bits;
using testing::Outcome;
using testing::run_evowalk;
using testing::ScratchDir;

// A small gait map: CVT-MAP-Elites over the four legs' duty factors, the sine controller, 2 s
// episodes, 4 generations of 24.
const std::string kMapJob = R"([run]
name = "map"
seed = 3
generations = 4
fitness_threshold = 1e9

[algorithm]
kind = "map_elites"

[map_elites]
descriptors = ["front_left_duty", "front_right_duty", "hind_left_duty", "hind_right_duty"]
cells = 40
cvt_samples = 2000

[controller]
kind = "sine"

[ga]
population = 24
elitism = 0

[log]
genomes = "elites"

[sim]
max_time = 2.0

[fitness]
kind = "speed"
)";

class Adapt : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string job = dir_.file("map.toml", kMapJob);
    const Outcome made = run_evowalk("run " + job + " --quiet --out " + dir_.path("out"));
    ASSERT_EQ(made.code, 0) << made.output;
    map_ = dir_.path("out/map/run.h5");
  }

  Outcome adapt(const std::string& args, const std::string& env = "OMP_NUM_THREADS=2") {
    return run_evowalk("adapt " + map_ + " " + args + " 2>&1", env);
  }

  // The map's elites, as the archive after the last generation holds them.
  LoggedArchive archive() const {
    return read_archive(map_, 0, read_run_info(map_).generations - 1);
  }

  ScratchDir dir_;
  std::string map_;
};

TEST_F(Adapt, TheMapsBestOnTheIntactWalkerReproducesItsLoggedFitness) {
  const std::string out = dir_.path("best.h5");
  const Outcome r = adapt("--damage none --method best --out " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  const AdaptLog log = read_adapt_log(out);
  const LoggedArchive a = archive();
  double best = -1e300;
  std::int64_t best_cell = -1;
  std::size_t filled = 0;
  for (std::int64_t c = 0; c < a.cells; ++c) {
    const double f = a.values[static_cast<std::size_t>(c * a.cell_size)];
    if (std::isnan(f)) continue;
    ++filled;
    if (f > best) best = f, best_cell = c;
  }
  ASSERT_EQ(log.inputs.cells.size(), filled);
  ASSERT_EQ(log.trials.trials(), 1);
  EXPECT_EQ(log.inputs.cells[static_cast<std::size_t>(log.trials.map_row[0])], best_cell);
  // The trial is the elite's own evaluation again: the same bits as the map logged.
  EXPECT_EQ(bits(log.trials.results[0].fitness), bits(best));
  EXPECT_CONTAINS(r.output, "damage             none");
}

TEST_F(Adapt, TrialAndErrorIsLoggedReplaysBitForBitAndStartsFromTheMapsBest) {
  const std::string damage = "--damage missing_lower,leg=front_left";
  const std::string out = dir_.path("ite.h5"), best = dir_.path("best.h5");
  // alpha 1: done only once a trial is the best the model predicts, so the model chooses trials.
  const Outcome r = adapt(damage + " --trials 12 --alpha 1 --out " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  ASSERT_EQ(adapt(damage + " --method best --out " + best).code, 0);
  const AdaptLog log = read_adapt_log(out), unadapted = read_adapt_log(best);
  const AdaptTrials& t = log.trials;
  ASSERT_GE(t.trials(), 3);
  ASSERT_LE(t.trials(), 12);
  // The first trial is the map's best, unadapted, as the baseline tries it, to the bit.
  EXPECT_EQ(t.map_row[0], unadapted.trials.map_row[0]);
  EXPECT_EQ(bits(t.results[0].fitness), bits(unadapted.trials.results[0].fitness));
  EXPECT_EQ(bits(t.predicted_mean[0]),
            bits(log.inputs.fitness[static_cast<std::size_t>(t.map_row[0])]));
  // Each trial a cell of its own; the model after each trial over every cell of the map.
  std::set<std::int64_t> rows(t.map_row.begin(), t.map_row.end());
  EXPECT_EQ(rows.size(), t.map_row.size());
  EXPECT_EQ(t.model_mean.size(), t.map_row.size() * log.inputs.cells.size());
  double top = -1e300;
  for (const EvalResult& result : t.results) top = std::max(top, result.fitness);
  if (t.stop == AdaptStop::kReached) {
    EXPECT_GE(top, log.inputs.settings.alpha * t.best_prediction.back());
  } else {
    EXPECT_EQ(t.trials(), 12);
    EXPECT_LT(top, log.inputs.settings.alpha * t.best_prediction.back());
  }
  // The damage is in the job the trials ran, and every trial was the damaged walker's.
  const Job job = parse_job(log.inputs.job_text, "log");
  EXPECT_EQ(job.eval.damage.kind, DamageKind::kMissingLower);
  // Replayed from the log alone, on one thread: every bit again.
  const Outcome replay = run_evowalk("adapt --replay " + out + " 2>&1", "OMP_NUM_THREADS=1");
  EXPECT_EQ(replay.code, 0) << replay.output;
  EXPECT_CONTAINS(replay.output, "reproduced bit for bit");
}

// Overwrites element `index` of dataset `name` of `path` with `value`.
template <typename T>
void change_element(const std::string& path, const std::string& name, hsize_t index, T value) {
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  hid_t dset = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  hid_t space = H5Dget_space(dset);
  std::vector<hsize_t> dims(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  std::vector<hsize_t> at(dims.size(), 0);
  at.back() = index;  // the first row
  const hsize_t one[] = {1, 1, 1};
  H5Sselect_hyperslab(space, H5S_SELECT_SET, at.data(), nullptr, one, nullptr);
  hid_t memory = H5Screate_simple(1, one, nullptr);
  const hid_t type = std::is_same_v<T, double> ? H5T_NATIVE_DOUBLE : H5T_NATIVE_INT64;
  EXPECT_GE(H5Dwrite(dset, type, memory, space, H5P_DEFAULT, &value), 0);
  H5Sclose(memory), H5Sclose(space), H5Dclose(dset), H5Fclose(file);
}

void change_attribute(const std::string& path, const std::string& name, double value) {
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  hid_t attribute = H5Aopen(file, name.c_str(), H5P_DEFAULT);
  EXPECT_GE(H5Awrite(attribute, H5T_NATIVE_DOUBLE, &value), 0);
  H5Aclose(attribute), H5Fclose(file);
}

TEST_F(Adapt, ADamagedLogIsRefusedOrNotReproducedNamingWhatIsWrong) {
  const std::string out = dir_.path("ite.h5");
  ASSERT_EQ(adapt("--damage missing_lower,leg=hind_right --trials 5 --alpha 1 --out " + out).code,
            0);
  const auto damaged = [&](const std::string& name, auto change, int code,
                           const std::string& message) {
    const std::string copy = dir_.path(name + ".h5");
    std::filesystem::copy_file(out, copy);
    change(copy);
    const Outcome r = run_evowalk("adapt --replay " + copy + " 2>&1");
    EXPECT_EQ(r.code, code) << name << "\n" << r.output;
    EXPECT_CONTAINS(r.output, message);
  };
  damaged(
      "length", [](const std::string& p) { change_attribute(p, "length", std::nan("")); }, 2,
      "--length (length): nan must be a positive number");
  damaged(
      "fitness",
      [](const std::string& p) {
        change_element(p, "map/fitness", 0, std::numeric_limits<double>::infinity());
      },
      2, "map/fitness holds a value that is not finite");
  damaged(
      "row",
      [](const std::string& p) { change_element<std::int64_t>(p, "trial/map_row", 1, 99999); }, 2,
      "trial/map_row holds 99999");
  damaged(
      "cell", [](const std::string& p) { change_element<std::int64_t>(p, "trial/cell", 0, 12345); },
      2, "trial/cell[0] is 12345");
  damaged(
      "speed", [](const std::string& p) { change_element(p, "trial/speed", 1, 99.0); }, 1,
      "NOT reproduced: trial 1: trial/speed differs");
  damaged(
      "upper", [](const std::string& p) { change_element(p, "map/upper", 2, 0.0); }, 2,
      "map/lower and map/upper");
  // Options of a fresh adaptation are refused with --replay, named.
  const Outcome mixed = run_evowalk("adapt --replay " + out + " --alpha 0.5 --trials 3 2>&1");
  EXPECT_EQ(mixed.code, 2);
  EXPECT_CONTAINS(mixed.output, "--trials, --alpha cannot be combined");
}

TEST_F(Adapt, AReplayOfADamagedLogFailsNamingWhatDiffers) {
  const std::string out = dir_.path("ite.h5");
  ASSERT_EQ(
      adapt("--damage weak,leg=hind_right,joint=shoulder,fraction=0.2 --trials 4 --alpha 1 --out " +
            out)
          .code,
      0);
  // Change the model's first prediction.
  hid_t file = H5Fopen(out.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  hid_t dset = H5Dopen2(file, "model/mean", H5P_DEFAULT);
  std::vector<double> values(
      static_cast<std::size_t>(H5Sget_simple_extent_npoints(H5Dget_space(dset))));
  H5Dread(dset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
  values[0] += 1e-9;
  H5Dwrite(dset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
  H5Dclose(dset);
  H5Fclose(file);
  const Outcome replay = run_evowalk("adapt --replay " + out + " 2>&1");
  EXPECT_EQ(replay.code, 1) << replay.output;
  EXPECT_CONTAINS(replay.output, "NOT reproduced: model/mean differs");
}

TEST_F(Adapt, RandomTrialsAreDistinctElitesDrawnFromTheSeed) {
  const std::string damage = "--damage short,leg=hind_left,fraction=0.3 --method random ";
  ASSERT_EQ(adapt(damage + "--trials 8 --seed 5 --out " + dir_.path("a.h5")).code, 0);
  ASSERT_EQ(adapt(damage + "--trials 8 --seed 5 --out " + dir_.path("b.h5")).code, 0);
  ASSERT_EQ(adapt(damage + "--trials 8 --seed 6 --out " + dir_.path("c.h5")).code, 0);
  const AdaptLog a = read_adapt_log(dir_.path("a.h5")), b = read_adapt_log(dir_.path("b.h5")),
                 c = read_adapt_log(dir_.path("c.h5"));
  ASSERT_EQ(a.trials.trials(), 8);
  EXPECT_EQ(std::set<std::int64_t>(a.trials.map_row.begin(), a.trials.map_row.end()).size(), 8u);
  EXPECT_EQ(a.trials.map_row, b.trials.map_row);
  EXPECT_NE(a.trials.map_row, c.trials.map_row);
  // More trials than elites: every elite once, then done.
  const std::size_t elites = a.inputs.cells.size();
  ASSERT_EQ(adapt(damage + "--trials 1000 --out " + dir_.path("all.h5")).code, 0);
  const AdaptLog all = read_adapt_log(dir_.path("all.h5"));
  EXPECT_EQ(static_cast<std::size_t>(all.trials.trials()), elites);
  EXPECT_EQ(all.trials.stop, AdaptStop::kExhausted);
}

TEST_F(Adapt, TheGaFromScratchSpendsEveryTrialAndReplays) {
  const std::string out = dir_.path("ga.h5");
  const Outcome r = adapt(
      "--damage locked,leg=front_right,joint=elbow,angle=-30 --method ga --trials 11 --out " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  const AdaptLog log = read_adapt_log(out);
  ASSERT_EQ(log.trials.trials(), 11);
  for (std::int64_t row : log.trials.map_row) EXPECT_EQ(row, -1);
  EXPECT_EQ(log.trials.stop, AdaptStop::kTrials);
  const Outcome replay = run_evowalk("adapt --replay " + out + " 2>&1", "OMP_NUM_THREADS=1");
  EXPECT_EQ(replay.code, 0) << replay.output;
  EXPECT_CONTAINS(replay.output, "reproduced bit for bit");
}

TEST_F(Adapt, BadInputIsRefusedNamingItAndNothingIsOverwritten) {
  const auto refused = [&](const std::string& args, const std::string& message) {
    const Outcome r = adapt(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_CONTAINS(r.output, message);
  };
  refused("--damage broken", "damage.kind");
  refused("--damage leg=front_left", "must start with the kind");
  refused("--damage locked,hind_left", "is not key=value");
  refused("--damage weak,fraction=3", "damage.fraction");
  refused("", "--damage is required");
  refused("--damage none --method magic", "--method: 'magic' is not one of ite, best, random, ga");
  refused("--damage none --trials 0", "--trials (max_trials): 0 is out of range");
  refused("--damage none --noise 1e-300", "--noise (noise)");
  refused("--damage none --generation -5", "--generation: -5 is not a generation");
  refused("--damage none --alpha 1.5", "--alpha");
  refused("--damage none --set controller.kind=seed",
          "controller.ranges.frequency: no such gene for controller kind 'seed'");
  refused("--damage none --island 3", "--island: 3 is out of range");
  const std::string kept = dir_.file("kept.h5", "not to be lost");
  refused("--damage none --out " + kept, "exists");
  std::ifstream in(kept);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "not to be lost");
  // A run without an archive is no map.
  const std::string ga_job = dir_.file("ga.toml",
                                       "[run]\nname = \"ga\"\ngenerations = 1\n"
                                       "[ga]\npopulation = 4\nelitism = 1\n"
                                       "[sim]\nmax_time = 0.5\n");
  ASSERT_EQ(run_evowalk("run " + ga_job + " --quiet --out " + dir_.path("ga")).code, 0);
  const Outcome no_map = run_evowalk("adapt " + dir_.path("ga/ga/run.h5") + " --damage none 2>&1");
  EXPECT_EQ(no_map.code, 2);
  EXPECT_CONTAINS(no_map.output, "keeps no archive");
  // A damaged walker whose genes are not the map's: a map of a network, adapted with another.
  const std::string mlp_job = dir_.file("mlp.toml", kMapJob);
  const std::string mlp_args =
      " --quiet --set run.name=mlp --set controller.kind=mlp "
      "--set controller.hidden=[4] --set controller.inputs=[\\\"clock\\\"]";
  ASSERT_EQ(run_evowalk("run " + mlp_job + mlp_args + " --out " + dir_.path("mlp")).code, 0);
  const Outcome other = run_evowalk("adapt " + dir_.path("mlp/mlp/run.h5") +
                                    " --damage none --set controller.hidden=[5] 2>&1");
  EXPECT_EQ(other.code, 2);
  EXPECT_CONTAINS(other.output, "genes differ from the map's");
  const Outcome not_adapt = run_evowalk("adapt --replay " + map_ + " 2>&1");
  EXPECT_EQ(not_adapt.code, 2);
  EXPECT_CONTAINS(not_adapt.output, "not an evowalk adaptation log");
}

TEST_F(Adapt, InfoSummarisesAnAdaptationsLog) {
  const std::string out = dir_.path("random.h5");
  ASSERT_EQ(
      adapt("--damage short,leg=front_left,fraction=0.4 --method random --trials 3 --out " + out)
          .code,
      0);
  const AdaptLog log = read_adapt_log(out);
  const Outcome text = run_evowalk("info " + out + " 2>&1");
  EXPECT_EQ(text.code, 0) << text.output;
  EXPECT_CONTAINS(text.output, "method:       random, 3 trials at most; stopped: trials");
  EXPECT_CONTAINS(text.output, "damage:       short of the front_left leg, fraction 0.4");
  const Outcome json = run_evowalk("info --json " + out);
  ASSERT_EQ(json.code, 0) << json.output;
  const auto parsed = nlohmann::json::parse(json.output);
  EXPECT_EQ(parsed.at("trials"), 3);
  EXPECT_EQ(parsed.at("elites"), log.inputs.cells.size());
  double best = -1e300;
  for (const EvalResult& r : log.trials.results) best = std::max(best, r.fitness);
  EXPECT_EQ(parsed.at("best_fitness").get<double>(), best);
}

TEST_F(Adapt, RecordsATrialsEpisodeAsATrajectory) {
  const std::string out = dir_.path("ite.h5"), path = dir_.path("after.h5");
  ASSERT_EQ(adapt("--damage missing_lower,leg=hind_left --trials 3 --out " + out).code, 0);
  const Outcome r =
      run_evowalk("adapt --replay " + out + " --trajectory " + path + " --trajectory-trial 0 2>&1");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_CONTAINS(r.output, "(trial 0, ");
  const testing::Log t = testing::read_all(path);
  EXPECT_TRUE(t.count("position"));
  EXPECT_CONTAINS(t.at("job").text, "missing_lower");
}

}  // namespace
}  // namespace evowalk
