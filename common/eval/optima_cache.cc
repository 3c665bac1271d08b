#include "common/eval/optima_cache.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/base/fnv1a.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario.h"
#include "common/eval/certify.h"
#include "google/protobuf/util/message_differencer.h"
#include "proto/certify.pb.h"

namespace scoe {

std::string DefaultCacheDir() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg != nullptr && xdg[0] == '/') return absl::StrCat(xdg, "/scoe");
  const char* home = std::getenv("HOME");
  if (home != nullptr && home[0] != '\0') {
    return absl::StrCat(home, "/.cache/scoe");
  }
  return "";
}

std::string OptimaCachePath(const std::string& dir,
                            const FactoryLayout& layout) {
  return absl::StrFormat("%s/optima-%016x.pb", dir,
                         Fnv1a64(DeterministicBytes(layout.source)));
}

uint64_t MasksDigest(absl::Span<const uint64_t> masks) {
  Fnv1a64Hasher hash;
  for (uint64_t m : masks) hash.UpdateLittleEndian(m, 8);
  return hash.digest();
}

uint64_t OptimaDigest(absl::Span<const int> optima) {
  Fnv1a64Hasher hash;
  for (int o : optima) hash.UpdateLittleEndian(static_cast<uint32_t>(o), 4);
  return hash.digest();
}

absl::StatusOr<std::vector<int>> OptimaFromCache(
    const OptimaCache& cache, const FactoryLayout& layout,
    absl::Span<const uint64_t> masks, absl::string_view name) {
  auto bad = [&](const std::string& what) {
    return absl::DataLossError(absl::StrCat(name, " ", what));
  };
  if (cache.format_version() != kOptimaCacheFormatVersion) {
    return bad(absl::StrCat("has format_version ", cache.format_version(),
                            " (this build reads ", kOptimaCacheFormatVersion,
                            ")"));
  }
  if (!google::protobuf::util::MessageDifferencer::Equivalent(cache.layout(),
                                                              layout.source)) {
    return bad("belongs to another layout");
  }
  if (cache.count() != static_cast<int64_t>(masks.size()) ||
      cache.optimum_size() != cache.count()) {
    return bad(absl::StrCat("holds ", cache.optimum_size(), " optima for ",
                            cache.count(), " scenarios; the layout has ",
                            masks.size()));
  }
  if (cache.masks_digest() != MasksDigest(masks)) {
    return bad("lists the scenarios in another order");
  }
  std::vector<int> optima(cache.optimum().begin(), cache.optimum().end());
  if (cache.optimum_digest() != OptimaDigest(optima)) {
    return bad("fails its digest (corrupt)");
  }
  // Every optimum is the valid actions' reward less some moves
  // (docs/domain.md).
  const int best = layout.total_valid_actions * layout.reward_valid;
  const int worst = best + layout.max_steps * layout.reward_move;
  for (size_t i = 0; i < optima.size(); ++i) {
    if (optima[i] != kNoPlan && (optima[i] > best || optima[i] < worst)) {
      return bad(absl::StrCat("has optimum ", optima[i], " at ", i,
                              ", outside ", worst, " to ", best));
    }
  }
  return optima;
}

absl::StatusOr<std::vector<int>> LoadOptimaCache(
    const std::string& path, const FactoryLayout& layout,
    absl::Span<const uint64_t> masks) {
  if (::access(path.c_str(), F_OK) != 0) {
    return absl::NotFoundError(absl::StrCat("no optima cache at '", path, "'"));
  }
  OptimaCache cache;
  if (auto s = ReadBinaryProto(path, &cache); !s.ok()) return s;
  return OptimaFromCache(cache, layout, masks,
                         absl::StrCat("optima cache '", path, "'"));
}

absl::Status SaveOptimaCache(const std::string& path,
                             const FactoryLayout& layout,
                             absl::Span<const uint64_t> masks,
                             absl::Span<const int> optima) {
  OptimaCache cache;
  cache.set_format_version(kOptimaCacheFormatVersion);
  *cache.mutable_layout() = layout.source;
  cache.set_count(static_cast<int32_t>(masks.size()));
  cache.set_masks_digest(MasksDigest(masks));
  cache.mutable_optimum()->Add(optima.begin(), optima.end());
  cache.set_optimum_digest(OptimaDigest(optima));
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (!dir.empty()) {
    if (auto s = MakeDirs(dir.string()); !s.ok()) return s;
  }
  // A name of this process's own, then one rename: concurrent writers of
  // the same layout never share a temporary file.
  const std::string mine = absl::StrCat(path, ".", ::getpid());
  if (auto s = WriteBinaryProto(mine, cache); !s.ok()) return s;
  if (std::rename(mine.c_str(), path.c_str()) != 0) {
    std::remove(mine.c_str());
    return absl::DataLossError(
        absl::StrCat("cannot rename '", mine, "' to '", path, "'"));
  }
  return absl::OkStatus();
}

SolvedOptima::SolvedOptima(const FactoryLayout& layout) : solver_(layout) {}

absl::StatusOr<int> SolvedOptima::Get(uint64_t mask) {
  if (auto it = cache_.find(mask); it != cache_.end()) return it->second;
  auto s = solver_.OptimalScore(ScenarioFromMask(mask));
  if (!s.ok()) return s.status();
  cache_.emplace(mask, *s);
  return *s;
}

}  // namespace scoe
