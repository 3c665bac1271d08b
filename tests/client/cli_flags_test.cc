// The numeric flags of every binary (scoe and its subcommands, scoe-server,
// scoe-worker), table-driven: each flag is given 0, -1, its range limits and
// one step beyond each, an overflowing value, NaN/infinity for floating flags
// and a word. A value outside the range must exit 2 with a message naming the
// flag, the value and the range; a value inside it must be accepted, which
// shows as the run stopping later, at a deliberately missing file that every
// row adds (so no row does real work).
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "tests/testing/cli_run.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

std::string TempPath(const std::string& name) {
  const char* tmp = std::getenv("TEST_TMPDIR");
  return absl::StrCat(tmp != nullptr ? tmp : "/tmp", "/scoe_flags_test_",
                      getpid(), "_", name);
}

using cli_test::Result;
using cli_test::RunBinary;

const std::string kMissing = "/nonexistent/scoe-flags-test";

enum class Kind { kInt, kUint64, kDouble };

struct FlagCase {
  std::string binary;             // relative to $SCOE_BIN_DIR
  std::vector<std::string> base;  // a command line that stops at kMissing
  std::string flag;
  Kind kind;
  // The documented range, as the flag's type would print it.
  long double lo, hi;
};

std::string Label(const FlagCase& c) {
  return absl::StrCat(c.binary, " ", absl::StrJoin(c.base, " "), " ", c.flag);
}

// Every numeric flag of every binary. `base` adds a missing file the command
// reads only after parsing: the layout, the model, the config or the token.
std::vector<FlagCase> Table() {
  const std::string scoe = "client/scoe";
  const long double u64max =
      static_cast<long double>(std::numeric_limits<uint64_t>::max());
  const std::vector<std::string> sample = {"scenario", "sample", "--layout",
                                           kMissing,   "--seed", "1",
                                           "--count",  "1"};
  const std::vector<std::string> get = {"scenario", "get",  "--layout",
                                        kMissing,   "--id", "0"};
  const std::vector<std::string> solve = {"solve", "--layout", kMissing,
                                          "--scenario", "0,0;0,1;0,2;0,3"};
  const std::vector<std::string> replay = {
      "replay",          "--layout",  kMissing, "--scenario",
      "0,0;0,1;0,2;0,3", "--actions", "N"};
  const std::vector<std::string> train = {
      "train", "--layout", kMissing, "--out", kMissing, "--episodes", "1"};
  const std::vector<std::string> eval = {"eval", "--model", kMissing};
  const std::vector<std::string> certify = {"certify", "--model", kMissing};
  const std::vector<std::string> certify_split = {"certify-split", "--model",
                                                  kMissing};
  const std::vector<std::string> imitate = {"imitate", "--layout", kMissing,
                                            "--out", TempPath("model.pb")};
  const std::vector<std::string> run = {"run", "--config", kMissing, "--out",
                                        TempPath("out")};
  const std::vector<std::string> compare = {"compare", "--config", kMissing,
                                            "--out", TempPath("out")};
  const std::vector<std::string> submit = {"submit", "--config", kMissing};
  const std::vector<std::string> sweep_run = {"sweep", "run", kMissing, "--out",
                                              TempPath("out")};
  const std::vector<std::string> watch = {"watch", "j1", "--token-file",
                                          kMissing};
  const std::vector<std::string> health = {"health", "--tls-ca", kMissing};
  const std::vector<std::string> server = {"--data-dir", TempPath("data"),
                                           "--token-file", kMissing};
  const std::vector<std::string> worker = {"--role", "learner", "--token-file",
                                           kMissing};
  std::vector<FlagCase> t = {
      {scoe, sample, "--seed", Kind::kUint64, 0, u64max},
      {scoe, sample, "--count", Kind::kInt, 1, 10000000},
      {scoe, get, "--id", Kind::kInt, 0,
       static_cast<long double>(std::numeric_limits<int64_t>::max())},
      {scoe, solve, "--max-steps", Kind::kInt, 1, 10000},
      {scoe, replay, "--max-steps", Kind::kInt, 1, 10000},
      {scoe, train, "--episodes", Kind::kInt, 1, 100000000},
      {scoe, train, "--seed", Kind::kUint64, 0, u64max},
      {scoe, train, "--max-steps", Kind::kInt, 1, 10000},
      {scoe, train, "--progress-seconds", Kind::kDouble, 0, 86400},
      {scoe, train, "--threads", Kind::kInt, 1, 2},
      {scoe, eval, "--count", Kind::kInt, 1, 1000000},
      {scoe, eval, "--seed", Kind::kUint64, 0, u64max},
      {scoe, eval, "--batch", Kind::kInt, 1, 10000},
      {scoe, certify, "--worst", Kind::kInt, 0, 100000},
      {scoe, certify, "--threads", Kind::kInt, 1, 1024},
      {scoe, certify, "--batch", Kind::kInt, 1, 10000},
      {scoe, certify_split, "--worst", Kind::kInt, 0, 100000},
      {scoe, certify_split, "--threads", Kind::kInt, 1, 1024},
      {scoe, certify_split, "--batch", Kind::kInt, 1, 10000},
      {scoe, imitate, "--seed", Kind::kUint64, 0, u64max},
      {scoe, imitate, "--max-steps", Kind::kInt, 1, 10000},
      {scoe, imitate, "--scenarios", Kind::kInt, 1, 10000000},
      {scoe, imitate, "--steps", Kind::kInt, 0, 10000000000},
      {scoe, imitate, "--dagger-rounds", Kind::kInt, 0, 1000},
      {scoe, imitate, "--dagger-scenarios", Kind::kInt, 1, 10000000},
      {scoe, imitate, "--dagger-steps", Kind::kInt, 0, 10000000000},
      {scoe, imitate, "--batch", Kind::kInt, 1, 4096},
      {scoe, imitate, "--learning-rate", Kind::kDouble, 1e-8, 1},
      {scoe, imitate, "--final-learning-rate", Kind::kDouble, 1e-8, 1},
      {scoe, compare, "--seeds", Kind::kUint64, 0, u64max},
      {scoe, compare, "--threads", Kind::kInt, 1, 1024},
      {scoe, watch, "--reconnect-seconds", Kind::kDouble, 0, 86400},
      {scoe, health, "--timeout", Kind::kDouble, 0.001, 3600},
      {"server/scoe-server", server, "--lease-seconds", Kind::kDouble, 0.1,
       86400},
      {"server/scoe-server", server, "--checkpoint-seconds", Kind::kDouble, 0,
       86400},
      {"server/scoe-server", server, "--checkpoint-units", Kind::kInt, 0,
       100000000},
      {"worker/scoe-worker", worker, "--max-units", Kind::kInt, 1, 1000000000},
      {"worker/scoe-worker", worker, "--train-threads", Kind::kInt, 1, 2},
      {"worker/scoe-worker", worker, "--depth", Kind::kInt, 0, 16},
      {"worker/scoe-worker", worker, "--lease-units", Kind::kInt, 1, 64},
      {"worker/scoe-worker", worker, "--lease-scenarios", Kind::kInt, 1,
       1000000},
  };
  // The job flags, shared by run, compare and submit (compare sets the seed
  // itself, from --seeds).
  for (const auto* job : {&run, &compare, &submit}) {
    if (job != &compare) {
      t.push_back({scoe, *job, "--seed", Kind::kUint64, 0, u64max});
    }
    t.push_back({scoe, *job, "--episodes", Kind::kInt, 1, 10000000});
    t.push_back({scoe, *job, "--mu", Kind::kInt, 2, 100000});
    t.push_back({scoe, *job, "--generations", Kind::kInt, 0, 100000});
    t.push_back({scoe, *job, "--learning-rate", Kind::kDouble, 1e-8, 1});
    t.push_back({scoe, *job, "--replay-fraction", Kind::kDouble, 0, 1});
    t.push_back({scoe, *job, "--min-distance", Kind::kInt, 0, 16});
    t.push_back({scoe, *job, "--certify-every", Kind::kInt, 0, 10000000});
    t.push_back({scoe, *job, "--max-steps", Kind::kInt, 1, 10000});
  }
  t.push_back({scoe, run, "--threads", Kind::kInt, 1, 1024});
  t.push_back({scoe, sweep_run, "--parallel", Kind::kInt, 1, 64});
  t.push_back({scoe, sweep_run, "--threads", Kind::kInt, 1, 1024});
  return t;
}

std::string IntText(long double v) {
  // Exact for every value of the table (integers up to 2^64 + 1).
  if (v < 0) return absl::StrCat("-", IntText(-v));
  const unsigned __int128 u = static_cast<unsigned __int128>(v);
  const uint64_t hi = static_cast<uint64_t>(u / 10000000000000000000ULL);
  const uint64_t lo = static_cast<uint64_t>(u % 10000000000000000000ULL);
  return hi == 0 ? absl::StrCat(lo) : absl::StrFormat("%d%019d", hi, lo);
}

struct Probe {
  std::string text;
  bool in_range;
};

std::vector<Probe> Probes(const FlagCase& c) {
  std::vector<Probe> p;
  auto add = [&](long double v) {
    const bool in = v >= c.lo && v <= c.hi;
    if (c.kind == Kind::kDouble) {
      p.push_back({absl::StrFormat("%.17g", static_cast<double>(v)), in});
    } else {
      p.push_back({IntText(v), in});
    }
  };
  add(0);
  add(-1);
  add(c.lo);
  add(c.hi);
  if (c.kind == Kind::kDouble) {
    // One step (of a double) beyond each limit, and one unit.
    add(std::nextafter(static_cast<double>(c.lo), -INFINITY));
    add(std::nextafter(static_cast<double>(c.hi), INFINITY));
    add(c.lo - 1);
    add(c.hi + 1);
    p.push_back({"1e999", false});
    p.push_back({"-1e999", false});
    p.push_back({"nan", false});
    p.push_back({"inf", false});
    p.push_back({"ten", false});
  } else {
    // lo - 1 and hi + 1 computed exactly (hi + 1 of a uint64 flag is 2^64).
    p.push_back({IntText(c.lo - 1), c.lo - 1 >= c.lo});
    p.push_back({IntText(c.hi + 1), false});
    p.push_back({"99999999999999999999999", false});
    p.push_back({"-99999999999999999999999", false});
    p.push_back({"1.5", false});
    p.push_back({"ten", false});
  }
  return p;
}

TEST(CliFlagsTest, EveryNumericFlagOfEveryBinary) {
  int refused = 0, accepted = 0;
  for (const FlagCase& c : Table()) {
    for (const Probe& probe : Probes(c)) {
      // The row's flag replaces the base's value for it, if any.
      std::vector<std::string> args;
      for (size_t i = 0; i < c.base.size(); ++i) {
        if (c.base[i] == c.flag) {
          ++i;
          continue;
        }
        args.push_back(c.base[i]);
      }
      args.push_back(c.flag);
      args.push_back(c.flag == "--seeds" ? absl::StrCat("1,", probe.text)
                                         : probe.text);
      const Result r = RunBinary(c.binary, args);
      const std::string what =
          absl::StrCat(Label(c), " ", probe.text, "\nstderr: ", r.err);
      EXPECT_EQ(r.code, 2) << what;
      if (probe.in_range) {
        ++accepted;
        // Accepted: the run got as far as the missing file.
        EXPECT_THAT(r.err, Not(HasSubstr(c.flag + ":"))) << what;
        EXPECT_THAT(r.err, HasSubstr(kMissing)) << what;
      } else {
        ++refused;
        EXPECT_THAT(r.err, HasSubstr(c.flag + ": ")) << what;
        EXPECT_THAT(r.err, HasSubstr(probe.text)) << what;
        const std::string range =
            c.kind == Kind::kDouble
                ? absl::StrFormat("allowed %g to %g", static_cast<double>(c.lo),
                                  static_cast<double>(c.hi))
                : absl::StrCat("allowed ", IntText(c.lo), " to ",
                               IntText(c.hi));
        EXPECT_THAT(r.err, HasSubstr(range)) << what;
        EXPECT_THAT(r.err, Not(HasSubstr(kMissing))) << what;
      }
    }
  }
  // Every row had both limits accepted and at least six values refused.
  const int rows = static_cast<int>(Table().size());
  EXPECT_GE(rows, 30);
  EXPECT_GE(accepted, 2 * rows);
  EXPECT_GE(refused, 6 * rows);
}

// A flag that is not given keeps the default; the same flag given as 0 is
// an error, never taken as "not given" (the bug this test guards).
TEST(CliFlagsTest, ZeroIsAValueNotAnAbsence) {
  for (const char* flag : {"--mu", "--episodes", "--learning-rate"}) {
    const Result r = RunBinary("client/scoe", {"run", "--preset", "quick", flag,
                                               "0", "--out", TempPath("zero")});
    EXPECT_EQ(r.code, 2) << flag;
    EXPECT_THAT(r.err, HasSubstr(absl::StrCat(flag, ": 0 is out of range")))
        << r.err;
  }
}

// `--flag=value` is parsed the same way as `--flag value`.
TEST(CliFlagsTest, EqualsFormIsCheckedToo) {
  const Result r = RunBinary(
      "client/scoe",
      {"scenario", "sample", "--count", "1", "--seed=99999999999999999999"});
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("--seed: 99999999999999999999 is out of range"));
  const Result ok = RunBinary("client/scoe", {"scenario", "sample", "--count=2",
                                              "--seed=18446744073709551615"});
  EXPECT_EQ(ok.code, 0) << ok.err;
}

}  // namespace
}  // namespace scoe
