// Reading a whole text file.
#include "common/text_file.h"

#include <fstream>
#include <sstream>

#include "common/check.h"

namespace grasp {

std::string read_text_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  GRASP_CHECK(in.good(), path.string(), ": cannot read");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace grasp
