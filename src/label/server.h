// `grasp label`'s HTTP server: the page (page/*, served from the binary) and the JSON API it uses —
// the image list, an image (rgb or depth view), an image's labels (read, and saved through
// label_store), and the model's suggested grasps. Only ImageFolder's files are read or written.
#pragma once
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "app/predict_plan.h"
#include "label/next_images.h"
#include "nn/models/grasp_model.h"

namespace grasp::label {

struct ServerOptions {
  std::filesystem::path data;           // the Cornell-layout folder
  std::string host = "127.0.0.1";       // where it listens
  int port = 8080;                      // 0: any free port (LabelServer::port says which)
  std::string token;                    // "": none asked (then only loopback Host headers are served)
  std::shared_ptr<nn::GraspModel> model;  // null: no suggestions
  app::FrameOptions frame;              // the suggestions' detection (top-k = how many)
  std::vector<RankedImage> order;       // grasp suggest's ranking: the list starts with these
  size_t max_body_bytes = 1 << 20;      // a larger request body is refused (413)
  std::function<void(const std::string&)> log;  // one line per refused request; default: stderr
};

// The API (every request also carries ?token=T or the header X-Grasp-Token when a token is set):
//   GET /                       the page; GET /page.js, /page.css its script and style
//   GET /api/images             {"images": [{"id", "labelled", "positives", "negatives", "depth", "rank",
//                               "score"}], "labelled", "unlabelled", "model", "ordered"}
//   GET /api/image?id=I&view=rgb|depth    the image (PNG)
//   GET /api/labels?id=I        labels_to_json; PUT the same to save (answers what was read back)
//   GET /api/suggestions?id=I   grasps_to_json of the model's top-k (404 without a model)
// Errors: {"error": "..."} with 400 (malformed), 403 (token, Host), 404 (no such image or path),
// 413 (body too large), 422 (labels that cannot be saved), 500 (a failure while saving or predicting).
class LabelServer {
 public:
  explicit LabelServer(ServerOptions options);  // lists the folder (grasp::Error if it is not one)
  ~LabelServer();
  LabelServer(const LabelServer&) = delete;
  LabelServer& operator=(const LabelServer&) = delete;

  // Binds host:port (grasp::RuntimeFailure when it cannot); returns the port.
  int bind();
  // Serves until stop() (from another thread). Requires bind().
  void run();
  void stop();

  int port() const;
  std::string url() const;  // http://host:port/ with ?token=T when a token is set
  size_t image_count() const;
  size_t labelled_count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// 32 hex digits from the system's random device (a token for --host).
std::string random_token();

}  // namespace grasp::label
