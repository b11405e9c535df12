// Parsing split specifications and building the index sets.
#include "data/split.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "common/check.h"
#include "common/suggest.h"
#include "common/safetensors.h"
#include "data/rng.h"

namespace grasp::data {
namespace {

std::vector<std::string> split_colon(const std::string& s, size_t max_parts) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (parts.size() + 1 < max_parts) {
    const size_t colon = s.find(':', start);
    if (colon == std::string::npos) break;
    parts.push_back(s.substr(start, colon - start));
    start = colon + 1;
  }
  parts.push_back(s.substr(start));
  return parts;
}

// "split spec" (data.split: the train side's fraction, in [0, 1]) or "label spec" (data.labels: the
// labelled fraction, in (0, 1]): what the messages call the text and the range they state.
struct SpecKind {
  const char* name;
  bool zero_allowed;
};
constexpr SpecKind kSplitSpec{"split spec", true}, kLabelSpec{"label spec", false};

double parse_fraction(const std::string& text, const std::string& spec, const char* form, SpecKind kind = kSplitSpec) {
  errno = 0;
  char* end = nullptr;
  const double f = std::strtod(text.c_str(), &end);
  GRASP_CHECK(!text.empty() && end == text.c_str() + text.size() && std::isfinite(f) && (kind.zero_allowed ? f >= 0 : f > 0) &&
                  f <= 1,
              kind.name, " \"", spec, "\": expected ", form, " with F a fraction in ", kind.zero_allowed ? "[0, 1]" : "(0, 1]",
              ", got \"", text, "\"");
  return f;
}

uint64_t parse_uint(const std::string& text, const std::string& spec, const char* form, const char* what,
                    SpecKind kind = kSplitSpec) {
  GRASP_CHECK(!text.empty() && text.find_first_not_of("0123456789") == std::string::npos && text.size() <= 19,
              kind.name, " \"", spec, "\": expected ", form, " with ", what, " a non-negative integer, got \"", text, "\"");
  return std::stoull(text);
}

uint32_t parse_seed(const std::string& text, const std::string& spec, const char* form, SpecKind kind = kSplitSpec) {
  const uint64_t seed = parse_uint(text, spec, form, "SEED", kind);
  GRASP_CHECK(seed <= 0xFFFFFFFFull, kind.name, " \"", spec, "\": expected ", form,
              " with SEED < 2^32 (numpy's legacy seed), got ", seed);
  return static_cast<uint32_t>(seed);
}

// floor(F * n) as the reference computes int(np.floor(split * dataset_size)).
size_t fraction_count(double f, size_t n) { return static_cast<size_t>(std::floor(f * static_cast<double>(n))); }

std::vector<size_t> sorted(std::vector<size_t> v) {
  std::sort(v.begin(), v.end());
  return v;
}

struct IdsFile {
  std::vector<size_t> train, test, labelled;
};

IdsFile read_ids_file(const std::filesystem::path& file, const std::vector<std::string>& ids, const std::string& spec,
                      SpecKind kind = kSplitSpec) {
  std::error_code ec;
  GRASP_CHECK(std::filesystem::is_regular_file(file, ec), kind.name, " \"", spec, "\": expected an ids file, got missing ",
              file.string(), did_you_mean_path(file));
  std::unordered_map<std::string, size_t> index;
  for (size_t i = 0; i < ids.size(); ++i) index[ids[i]] = i;
  std::ifstream in(file);
  IdsFile out;
  std::vector<int> seen(ids.size(), 0);  // bit 1 train, bit 2 test, bit 4 labelled
  size_t line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string tag, id, extra;
    if (!(words >> tag) || tag[0] == '#') continue;
    GRASP_CHECK(words >> id && !(words >> extra) && (tag == "train" || tag == "test" || tag == "labelled"), file.string(),
                ":", line_no, ": expected \"train ID\", \"test ID\" or \"labelled ID\", got \"", line, "\"");
    auto it = index.find(id);
    GRASP_CHECK(it != index.end(), file.string(), ":", line_no, ": expected an id of the dataset, got \"", id, "\"");
    const int bit = tag == "train" ? 1 : tag == "test" ? 2 : 4;
    GRASP_CHECK(!(seen[it->second] & bit), file.string(), ":", line_no, ": expected each id once per tag, got \"", tag,
                " ", id, "\" again");
    seen[it->second] |= bit;
    (bit == 1 ? out.train : bit == 2 ? out.test : out.labelled).push_back(it->second);
  }
  out.train = sorted(out.train);
  out.test = sorted(out.test);
  out.labelled = sorted(out.labelled);
  return out;
}

}  // namespace

Split make_split(const std::vector<std::string>& ids, const std::string& spec) {
  const size_t n = ids.size();
  Split split;
  split.spec = spec;
  const auto parts = split_colon(spec, 3);
  const std::string& kind = parts[0];
  if (kind == "all") {
    GRASP_CHECK(parts.size() == 1, "split spec \"", spec, "\": expected \"all\" without arguments");
    for (size_t i = 0; i < n; ++i) split.train.push_back(i);
    split.test = split.train;
  } else if (kind == "seq" || kind == "shuffle") {
    const bool shuffle = kind == "shuffle";
    const char* form = shuffle ? "shuffle:F:SEED" : "seq:F";
    GRASP_CHECK(parts.size() == (shuffle ? 3u : 2u), "split spec \"", spec, "\": expected ", form);
    const double f = parse_fraction(parts[1], spec, form);
    std::vector<size_t> order(n);
    for (size_t i = 0; i < n; ++i) order[i] = i;
    if (shuffle) order = numpy_permutation(n, parse_seed(parts[2], spec, form));
    const size_t k = fraction_count(f, n);
    split.train = sorted({order.begin(), order.begin() + k});
    split.test = sorted({order.begin() + k, order.end()});
  } else if (kind == "fold") {
    const char* form = "fold:K/N or fold:K/N:SEED";
    GRASP_CHECK(parts.size() == 2 || parts.size() == 3, "split spec \"", spec, "\": expected ", form);
    const size_t slash = parts[1].find('/');
    GRASP_CHECK(slash != std::string::npos, "split spec \"", spec, "\": expected ", form, ", got \"", parts[1], "\"");
    const uint64_t k = parse_uint(parts[1].substr(0, slash), spec, form, "K");
    const uint64_t folds = parse_uint(parts[1].substr(slash + 1), spec, form, "N");
    GRASP_CHECK(folds >= 2 && folds <= n, "split spec \"", spec, "\": expected 2 <= N <= ", n, " images, got N = ", folds);
    GRASP_CHECK(k >= 1 && k <= folds, "split spec \"", spec, "\": expected 1 <= K <= N = ", folds, ", got K = ", k);
    std::vector<size_t> order(n);
    for (size_t i = 0; i < n; ++i) order[i] = i;
    if (parts.size() == 3) order = numpy_permutation(n, parse_seed(parts[2], spec, form));
    const size_t begin = (k - 1) * n / folds, end = k * n / folds;
    for (size_t i = 0; i < n; ++i) (i >= begin && i < end ? split.test : split.train).push_back(order[i]);
    split.train = sorted(split.train);
    split.test = sorted(split.test);
  } else if (kind == "ids") {
    GRASP_CHECK(spec.size() > 4, "split spec \"", spec, "\": expected ids:FILE");
    const IdsFile f = read_ids_file(spec.substr(4), ids, spec);
    GRASP_CHECK(!f.train.empty() || !f.test.empty(), "split spec \"", spec,
                "\": expected train/test lines in the file, got none");
    split.train = f.train;
    split.test = f.test;
  } else {
    GRASP_FAIL("split spec \"", spec, "\": expected all, seq:F, shuffle:F:SEED, fold:K/N[:SEED] or ids:FILE");
  }
  return split;
}

std::vector<size_t> select_labelled(const std::vector<std::string>& ids, const std::vector<size_t>& train,
                                    const std::string& spec) {
  const auto parts = split_colon(spec, 3);
  std::vector<size_t> chosen;
  if (spec == "all") return train;
  if (parts[0] == "ids") {
    GRASP_CHECK(spec.size() > 4, "label spec \"", spec, "\": expected ids:FILE");
    const IdsFile f = read_ids_file(spec.substr(4), ids, spec, kLabelSpec);
    for (size_t i : f.labelled)
      GRASP_CHECK(std::binary_search(train.begin(), train.end(), i), "label spec \"", spec,
                  "\": expected labelled ids from the training set, got \"", ids[i], "\"");
    return f.labelled;
  }
  const bool shuffle = parts[0] == "shuffle", of_train = parts[0] == "train";
  const char* form = "all, seq:F, shuffle:F:SEED, train:F:SEED or ids:FILE";
  std::string fraction;
  if (parts.size() == 1) {
    char* end = nullptr;
    std::strtod(spec.c_str(), &end);
    GRASP_CHECK(spec.empty() || end != spec.c_str() + spec.size(), "label spec \"", spec,
                "\": a bare fraction is ambiguous: write train:", spec,
                ":SEED (that fraction of the training images, drawn by a seeded shuffle, as the sweeps do) or seq:", spec,
                " (the reference's split ratio: the first floor(F x all images) of the training side, in file order)");
    GRASP_FAIL("label spec \"", spec, "\": expected ", form);
  } else if (parts[0] == "seq" && parts.size() == 2) fraction = parts[1];
  else if ((shuffle || of_train) && parts.size() == 3) fraction = parts[1];
  else GRASP_FAIL("label spec \"", spec, "\": expected ", form);
  const double f = parse_fraction(fraction, spec, form, kLabelSpec);
  const size_t base = of_train ? train.size() : ids.size();
  const size_t count = fraction_count(f, base);
  GRASP_CHECK(count <= train.size(), "label spec \"", spec, "\": expected at most ", train.size(),
              " labelled training images, got floor(", f, " * ", ids.size(), ") = ", count);
  GRASP_CHECK(count > 0, "label spec \"", spec, "\": leaves no labelled image (floor(", f, " * ", base, ") = 0 of ",
              train.size(), " training images)");
  if (!shuffle && !of_train) return {train.begin(), train.begin() + count};
  const auto order = numpy_permutation(train.size(), parse_seed(parts[2], spec, of_train ? "train:F:SEED" : "shuffle:F:SEED", kLabelSpec));
  for (size_t i = 0; i < count; ++i) chosen.push_back(train[order[i]]);
  return sorted(chosen);
}

void write_split_file(const std::filesystem::path& file, const std::vector<std::string>& ids, const Split& split,
                      const std::vector<size_t>* labelled) {
  std::ostringstream out;
  out << "# split " << split.spec << ": " << ids.size() << " images, " << split.train.size() << " train, "
      << split.test.size() << " test";
  if (labelled) out << ", " << labelled->size() << " labelled";
  out << "\n";
  for (size_t i : split.train) out << "train " << ids.at(i) << "\n";
  for (size_t i : split.test) out << "test " << ids.at(i) << "\n";
  if (labelled)
    for (size_t i : *labelled) out << "labelled " << ids.at(i) << "\n";
  const std::string text = out.str();
  write_file_atomic(file, text.data(), text.size());
}

}  // namespace grasp::data
