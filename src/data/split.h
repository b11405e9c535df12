// Train/test split specifications shared by training and evaluation, and RGI-NNet label fractions.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace grasp::data {

// A split of a dataset's images (indices into its sorted id list, ascending on each side).
struct Split {
  std::string spec;
  std::vector<size_t> train;
  std::vector<size_t> test;
};

// Split specifications (n = number of images, sorted as the dataset sorts them):
//   all              train = test = every image
//   seq:F            first floor(F n) images train, the rest test (the reference default,
//                    object-wise-like on Cornell); F in [0, 1]
//   shuffle:F:SEED   numpy's np.random.seed(SEED); shuffle(range(n)), then as seq:F (the
//                    reference's --ds-shuffle: image-wise)
//   fold:K/N         N contiguous blocks [floor((K-1) n / N), floor(K n / N)); block K (1-based) is
//                    test, the rest train; fold:K/N:SEED cuts the blocks from the SEED shuffle
//   ids:FILE         the `train ID` / `test ID` lines of FILE (as written by write_split_file)
// Throws grasp::Error naming the spec and what was expected.
Split make_split(const std::vector<std::string>& ids, const std::string& spec);

// Which training images keep their labels (RGI-NNet's split ratio). Specs:
//   all              every training image
//   seq:F            the first floor(F * dataset_size) training images (ascending), F in (0, 1] —
//                    F is a fraction of the whole dataset, as the reference's --split (a bare F
//                    is refused as ambiguous, naming both seq:F and train:F:SEED)
//   shuffle:F:SEED   floor(F * dataset_size) training images drawn by numpy's SEED shuffle
//   train:F:SEED     floor(F * training images) drawn by numpy's SEED shuffle of the training ids:
//                    the same seed gives nested sets (0.1 within 0.3 ...) and the same images to
//                    every method, whatever the dataset size; F in (0, 1]
//   ids:FILE         the `labelled ID` lines of FILE
// Returns ascending dataset indices, a subset of `train`; throws when more are asked than exist,
// for F = 0 and when no image is left.
std::vector<size_t> select_labelled(const std::vector<std::string>& ids, const std::vector<size_t>& train,
                                    const std::string& spec);

// Writes the chosen ids: a "# split ..." comment, then `train ID`, `test ID` and (when given)
// `labelled ID` lines. Atomic (temporary file + rename).
void write_split_file(const std::filesystem::path& file, const std::vector<std::string>& ids, const Split& split,
                      const std::vector<size_t>* labelled = nullptr);

}  // namespace grasp::data
