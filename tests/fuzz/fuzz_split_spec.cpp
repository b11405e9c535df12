// Fuzzes the split and label specs (data::make_split, data::select_labelled) over datasets of 0 to 75 images.
// Input: line 1 the split spec, line 2 the label spec (optional), the rest the ids file that "ids:..." specs read
// (any "ids:X" is pointed at a temporary file holding that rest, so no other file is ever read).
#include <algorithm>
#include <cstdint>
#include <cstdio>

#include "common/check.h"
#include "data/split.h"
#include "fuzz/fuzz_util.h"

namespace {

bool valid_indices(const std::vector<size_t>& v, size_t n) {
  return std::is_sorted(v.begin(), v.end()) && std::adjacent_find(v.begin(), v.end()) == v.end() &&
         (v.empty() || v.back() < n);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace grasp;
  static fuzz::TempFile file("split", ".ids");
  const std::string text = fuzz::as_text(data, size);
  const size_t nl1 = text.find('\n');
  std::string spec = text.substr(0, nl1), label_spec;
  std::string rest;
  if (nl1 != std::string::npos) {
    const size_t nl2 = text.find('\n', nl1 + 1);
    label_spec = text.substr(nl1 + 1, nl2 == std::string::npos ? std::string::npos : nl2 - nl1 - 1);
    if (nl2 != std::string::npos) rest = text.substr(nl2 + 1);
  }
  const bool uses_file = spec.rfind("ids:", 0) == 0 || label_spec.rfind("ids:", 0) == 0;
  if (uses_file) file.write(reinterpret_cast<const uint8_t*>(rest.data()), rest.size());
  if (spec.rfind("ids:", 0) == 0 && spec.size() > 4) spec = "ids:" + file.path().string();
  if (label_spec.rfind("ids:", 0) == 0 && label_spec.size() > 4) label_spec = "ids:" + file.path().string();

  for (size_t n : {0, 1, 2, 7, 75}) {
    std::vector<std::string> ids;
    for (size_t i = 0; i < n; ++i) {
      char name[16];
      std::snprintf(name, sizeof name, "pcd%04zu", 100 + i);
      ids.push_back(name);
    }
    data::Split split;
    try {
      split = data::make_split(ids, spec);
    } catch (const Error&) {
      continue;
    }
    if (!valid_indices(split.train, n) || !valid_indices(split.test, n)) fuzz::fail("make_split: bad indices for", spec);
    if (spec != "all" && spec.rfind("ids:", 0) != 0) {
      std::vector<size_t> both = split.train;
      both.insert(both.end(), split.test.begin(), split.test.end());
      std::sort(both.begin(), both.end());
      for (size_t i = 0; i < both.size(); ++i)
        if (both[i] != i || both.size() != n) fuzz::fail("make_split: not a partition of the images for", spec);
    }
    if (nl1 == std::string::npos) continue;
    try {
      const std::vector<size_t> chosen = data::select_labelled(ids, split.train, label_spec);
      if (!valid_indices(chosen, n)) fuzz::fail("select_labelled: bad indices for", label_spec);
      for (size_t i : chosen)
        if (!std::binary_search(split.train.begin(), split.train.end(), i))
          fuzz::fail("select_labelled: an index outside the training set for", label_spec);
    } catch (const Error&) {
    }
  }
  return 0;
}
