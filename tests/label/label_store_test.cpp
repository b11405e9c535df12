// grasp label's files: only the Cornell names inside DIR are found (links out refused), saves are
// checked, atomic, keep the first previous version as .bak and read back; what it writes loads in
// grasp train's reader unchanged.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "data/cornell.h"
#include "data/fixture_dataset.h"
#include "data/rect_io.h"
#include "common/check.h"
#include "label/image_folder.h"
#include "label/label_store.h"
#include "support/cli_run.h"

namespace fs = std::filesystem;
using namespace grasp;
using namespace grasp::label;
using grasp::testing::Scratch;
using grasp::testing::slurp;

namespace {

GraspRect rect(double x0, double y0, double x1, double y1, double jaw) {
  return {{PointRC{y0 - jaw / 2, x0}, PointRC{y1 - jaw / 2, x1}, PointRC{y1 + jaw / 2, x1}, PointRC{y0 + jaw / 2, x0}}};
}

}  // namespace

TEST(ImageFolder, ListsTheCornellImagesAndFindsOnlyTheirExactIds) {
  Scratch s("label_folder");
  grasp::testing::write_cornell_fixture(s.dir / "data", 4);
  std::ofstream(s.dir / "data/01/notes.png") << "x";    // not a Cornell name
  std::ofstream(s.dir / "data/01/pcd12r.png") << "x";   // neither
  fs::create_directories(s.dir / "data/.hidden");
  const ImageFolder folder(s.dir / "data");
  ASSERT_EQ(folder.images().size(), 4u);
  EXPECT_EQ(folder.images()[0].id, "01/pcd0100");
  EXPECT_EQ(folder.images()[1].id, "01/pcd0102");
  ASSERT_NE(folder.find("02/pcd0101"), nullptr);
  EXPECT_FALSE(folder.images()[0].depth.empty());
  for (const std::string bad : {"../data/01/pcd0100", "01/../01/pcd0100", "/etc/passwd", "01/pcd0100r.png", "01%2fpcd0100",
                                "01/pcd0100/", "", "pcd0100", "01//pcd0100"})
    EXPECT_EQ(folder.find(bad), nullptr) << bad;
  EXPECT_THROW(ImageFolder(s.dir / "nothing"), Error);
  fs::create_directories(s.dir / "empty");
  EXPECT_THROW(ImageFolder(s.dir / "empty"), Error);
}

TEST(ImageFolder, AnImageOrFolderLinkedFromOutsideIsNotListed) {
  Scratch s("label_links");
  grasp::testing::write_cornell_fixture(s.dir / "outside", 2);
  grasp::testing::write_cornell_fixture(s.dir / "data", 2);
  fs::create_symlink(s.dir / "outside/01", s.dir / "data/03");                             // a folder out
  fs::create_symlink(s.dir / "outside/02/pcd0101r.png", s.dir / "data/01/pcd0177r.png");  // a file out
  fs::create_symlink(s.dir / "data/01/pcd0100r.png", s.dir / "data/01/pcd0178r.png");      // a link inside: fine
  const ImageFolder folder(s.dir / "data");
  EXPECT_EQ(folder.find("03/pcd0100"), nullptr);
  EXPECT_EQ(folder.find("01/pcd0177"), nullptr);
  EXPECT_NE(folder.find("01/pcd0178"), nullptr);
  EXPECT_EQ(folder.skipped_outside(), 2u);
}

TEST(LabelStore, SaveIsReadBackKeepsTheFirstVersionAsBakAndLoadsInTheDatasetReader) {
  Scratch s("label_save");
  grasp::testing::write_cornell_fixture(s.dir / "data", 2);
  const ImageFolder folder(s.dir / "data");
  const LabelImage& image = *folder.find("01/pcd0100");
  const std::string original = slurp(image.positive);
  const Labels before = read_labels(folder, image);
  ASSERT_EQ(before.positive.size(), 3u);
  EXPECT_TRUE(before.negative.empty());  // no cneg file: no negatives

  Labels mine;
  mine.positive = {rect(200.25, 150, 300.125, 150, 30), rect(100, 100, 140, 130, 12)};
  mine.negative = {rect(400, 300, 450, 310, 20)};
  SaveResult r = save_labels(folder, image, mine);
  EXPECT_FALSE(r.removed);
  ASSERT_EQ(r.backups.size(), 1u);  // cpos existed; cneg did not
  EXPECT_EQ(slurp(image.positive.string() + ".bak"), original);
  ASSERT_EQ(r.written.positive.size(), 2u);
  EXPECT_DOUBLE_EQ(r.written.positive[0].pts[0].c, 200.25);
  EXPECT_DOUBLE_EQ(r.written.positive[0].pts[1].c, 300.125);
  EXPECT_EQ(r.written.negative.size(), 1u);
  EXPECT_EQ(slurp(image.positive).substr(0, 16), "200.250 135.000\n");

  // A second save overwrites again but keeps the first .bak (the version before grasp label).
  mine.positive.pop_back();
  r = save_labels(folder, image, mine);
  EXPECT_TRUE(r.backups.empty()) << r.backups.front();  // cpos has its .bak; cneg did not change
  EXPECT_EQ(slurp(image.positive.string() + ".bak"), original);
  EXPECT_EQ(read_labels(folder, image).positive.size(), 1u);

  // grasp train's reader takes the folder as it is now, with these rectangles (rounded as it rounds).
  const data::CornellDataset ds(s.dir / "data");
  const auto& rects = ds.rects(ds.index_of("pcd0100"));
  ASSERT_EQ(rects.size(), 1u);
  EXPECT_EQ(rects[0].pts[0].c, 200);
  EXPECT_EQ(rects[0].pts[1].c, 300);

  // Nothing left: the image is unlabelled again (its files moved or removed, never half of them).
  r = save_labels(folder, image, Labels{});
  EXPECT_TRUE(r.removed);
  EXPECT_FALSE(ImageFolder::labelled(image));
  EXPECT_FALSE(fs::exists(image.negative));
}

TEST(LabelStore, RectanglesThatCannotBeSavedAreRefusedAndNothingIsWritten) {
  Scratch s("label_refuse");
  grasp::testing::write_cornell_fixture(s.dir / "data", 1);
  const ImageFolder folder(s.dir / "data");
  const LabelImage& image = *folder.find("01/pcd0100");
  const std::string original = slurp(image.positive);
  const GraspRect ok = rect(200, 150, 300, 150, 30);
  const std::vector<Labels> bad = {
      {{rect(200, 150, 200, 150, 30)}, {}},                           // no area
      {{ok, rect(5000, 150, 5100, 150, 30)}, {}},                     // far outside the 640 x 480 image
      {{rect(NAN, 150, 300, 150, 30)}, {}},                           // not finite
      {{}, {ok}},                                                     // negatives without a positive
      {std::vector<GraspRect>(kMaxRectsPerKind + 1, ok), {}},         // too many
  };
  for (const Labels& l : bad) EXPECT_THROW(save_labels(folder, image, l), Error);
  EXPECT_EQ(slurp(image.positive), original);
  EXPECT_FALSE(fs::exists(image.positive.string() + ".bak"));
}

TEST(LabelStore, ALabelFileThatIsALinkIsNeitherReadNorWritten) {
  Scratch s("label_link_file");
  grasp::testing::write_cornell_fixture(s.dir / "data", 1);
  std::ofstream(s.dir / "secret.txt") << "1 2\n3 4\n5 6\n7 8\n";
  const ImageFolder folder(s.dir / "data");
  const LabelImage& image = *folder.find("01/pcd0100");
  fs::create_symlink(s.dir / "secret.txt", image.negative);
  EXPECT_THROW(read_labels(folder, image), Error);
  EXPECT_THROW(save_labels(folder, image, Labels{{rect(200, 150, 300, 150, 30)}, {}}), Error);
  EXPECT_EQ(slurp(s.dir / "secret.txt"), "1 2\n3 4\n5 6\n7 8\n");
}
