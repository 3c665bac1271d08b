#include "common/runner/local_runner.h"

#include <algorithm>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/runner/unit_runner.h"

namespace scoe {

absl::StatusOr<std::unique_ptr<Coordinator>> RunJob(
    const JobSpec& spec, int threads, const ProgressFn& progress) {
  auto job = Coordinator::Create(spec);
  if (!job.ok()) return job.status();
  Coordinator& c = **job;
  threads = std::max(1, threads);
  std::vector<std::unique_ptr<UnitRunner>> runners;
  for (int i = 0; i < threads; ++i)
    runners.push_back(std::make_unique<UnitRunner>());
  // A training unit runs alone (training is sequential) on runners[0], so it
  // may take the second core.
  runners[0]->set_parallel_training(threads >= 2);
  if (progress) progress(c);
  while (!c.done()) {
    std::vector<WorkUnit> units = c.TakeUnits();
    if (units.empty()) {
      if (!c.status().ok()) return c.status();
      return absl::InternalError("coordinator has no work but is not done");
    }
    std::vector<absl::StatusOr<UnitResult>> results(
        units.size(), absl::UnknownError("not run"));
    const Model& model = c.model();
    auto run = [&](size_t i, UnitRunner& runner) {
      results[i] = runner.Run(units[i], model);
    };
    const int n = std::min<int>(threads, units.size());
    if (n <= 1) {
      for (size_t i = 0; i < units.size(); ++i) run(i, *runners[0]);
    } else {
      std::vector<std::thread> pool;
      for (int t = 0; t < n; ++t) {
        pool.emplace_back([&, t]() {
          for (size_t i = t; i < units.size(); i += n) run(i, *runners[t]);
        });
      }
      for (auto& th : pool) th.join();
    }
    for (auto& r : results) {
      if (!r.ok()) return r.status();
      if (auto s = c.Complete(*r); !s.ok()) return s;
      if (progress) progress(c);
    }
  }
  return job;
}

}  // namespace scoe
