// `grasp label`: the labelling page for a Cornell-layout folder in the browser (draw and edit grasp
// rectangles, accept the model's suggestions, save pcdNNNNcpos/cneg.txt atomically); docs/labelling.md.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "cli/command.h"
#include "cli/frame_options.h"
#include "common/check.h"
#include "common/suggest.h"
#include "label/image_folder.h"
#include "label/suggest_run.h"
#ifdef GRASP_HAVE_HTTPLIB
#include "label/server.h"
#endif

namespace fs = std::filesystem;

namespace grasp::cli {
namespace {

struct LabelArgs {
  std::string data, checkpoint, host = "127.0.0.1", order;
  int port = 8080;
  DetectArgs detect;
};

int run_label(LabelArgs a) {
  GRASP_CHECK(fs::is_directory(a.data), "--data: expected a folder of Cornell-layout images, got '", a.data, "'",
              did_you_mean_path(a.data));
  GRASP_CHECK(a.port >= 0 && a.port <= 65535, "--port: expected 0 (any free port) to 65535, got ", a.port);
  GRASP_CHECK(a.checkpoint.empty() || fs::is_regular_file(a.checkpoint), "--checkpoint: expected a weights file, got '",
              a.checkpoint, "'", did_you_mean_path(a.checkpoint));
#ifndef GRASP_HAVE_HTTPLIB
  GRASP_FAIL("label: this grasp was built without cpp-httplib (Debian's libcpp-httplib-dev was not found when CMake "
             "configured it); scripts/setup.sh installs it, then reconfigure");
#else
  label::ServerOptions options;
  options.data = a.data;
  options.host = a.host;
  options.port = a.port;
  if (a.host != "127.0.0.1") options.token = label::random_token();  // reachable from elsewhere: ask for a token
  options.frame = a.detect.frame_options();
  if (!a.order.empty()) options.order = label::read_suggestions(a.order);
  if (!a.checkpoint.empty()) options.model = nn::load_model(a.checkpoint);
  label::LabelServer server(options);
  server.bind();
  std::printf("grasp label: %zu images in %s (%zu labelled)%s%s\n", server.image_count(), a.data.c_str(),
              server.labelled_count(), options.model ? ", suggestions from " : "", a.checkpoint.c_str());
  std::printf("grasp label: open %s   (Ctrl-C stops; every save is on disk when the page says so)\n",
              server.url().c_str());
  std::fflush(stdout);
  server.run();
  return 0;
#endif
}

const bool registered = register_command(
    {"label",
     "Label a folder's images in the browser: draw grasp rectangles, accept a model's suggestions, save Cornell files",
     [](CLI::App& sub) {
       auto a = std::make_shared<LabelArgs>();
       a->detect.top_k = 5;
       sub.add_option("--data", a->data, "Cornell-layout folder: pcdNNNNr.png (and d.tiff) in it or its subfolders")
           ->required();
       sub.add_option("--checkpoint", a->checkpoint, "Model weights: its top-k grasps are shown as suggestions");
       sub.add_option("--port", a->port, "Port (0: any free one, printed)")->capture_default_str();
       sub.add_option("--host", a->host,
                      "Address to listen on; anything but 127.0.0.1 requires the random token printed in the URL")
           ->capture_default_str();
       sub.add_option("--order", a->order, "grasp suggest --json file: list its images first, in its order");
       a->detect.add_to(sub);
       return [a] { return run_label(*a); };
     }});

}  // namespace
}  // namespace grasp::cli
