// ASCII PCD (Cornell pcdNNNN.txt) point clouds to depth images, as the reference depth script does.
#pragma once
#include <filesystem>
#include <vector>

#include <opencv2/core.hpp>

namespace grasp::data {

// Cornell images are 640 x 480; a point's index i maps to row = i / 640, col = i % 640.
inline constexpr int kCornellWidth = 640;
inline constexpr int kCornellHeight = 480;

struct PcdPoint {
  float x = 0, y = 0, z = 0;  // millimetres in the Cornell files
  long index = 0;             // pixel index into the 640 x 480 image
};

// Parses an ASCII PCD v0.7 file. Point lines are the lines with exactly 5 tokens whose first token
// parses as a float ("x y z rgb index"); the rest is header. Throws grasp::Error naming the file and
// line for a malformed point line, a binary DATA section, an index outside the image, or a POINTS
// header that disagrees with the number of point lines.
std::vector<PcdPoint> read_pcd(const std::filesystem::path& file);

// Depth image [480, 640] float32 in metres: value = |(x, y, z)| / 1000 at each point's pixel (later
// points overwrite earlier ones); pixels without a point are 0 (missing).
cv::Mat pcd_to_depth(const std::vector<PcdPoint>& points);

// The point-cloud files of a Cornell tree: DIR/*/pcd*[0-9].txt and DIR/pcd*[0-9].txt, sorted.
std::vector<std::filesystem::path> find_pcd_files(const std::filesystem::path& dir);

// pcdNNNN.txt -> the sibling pcdNNNN<suffix> (e.g. "d.tiff", "r.png").
std::filesystem::path pcd_sibling(const std::filesystem::path& pcd_file, const std::string& suffix);

}  // namespace grasp::data
