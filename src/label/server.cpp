// The HTTP side of `grasp label` on cpp-httplib: routes, the token and Host checks, errors as JSON
// with one log line each, and a lock around the model and around saves.
#include "label/server.h"

#include <httplib.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>

#include "common/check.h"
#include "common/safetensors.h"
#include "label/depth_view.h"
#include "label/image_folder.h"
#include "label/label_store.h"
#include "label/labels_json.h"
#include "label/page_assets.h"
#include "label/suggest_run.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace grasp::label {
namespace {

// A refusal with its HTTP status (the handlers' way of saying 404 or 403).
struct HttpError : Error {
  int status;
  HttpError(int s, const std::string& what) : Error(what), status(s) {}
};

// The request's text fit for one log line: control characters and overlong tails cut.
std::string printable(const std::string& s, size_t max = 160) {
  std::string out;
  for (char c : s.substr(0, max)) out += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) ? '?' : c;
  return s.size() > max ? out + "..." : out;
}

bool equal_in_constant_time(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ (i < b.size() ? b[i] : 0));
  return diff == 0;
}

bool loopback_host_header(const std::string& host) {
  const std::string name = host.substr(0, host[0] == '[' ? host.find(']') + 1 : host.find(':'));
  return name == "127.0.0.1" || name == "localhost" || name == "[::1]";
}

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  GRASP_RUNTIME_CHECK(in.good(), "cannot read ", file.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void send_json(httplib::Response& res, const json& j, int status = 200) {
  res.status = status;
  res.set_content(j.dump(), "application/json");
}

}  // namespace

struct LabelServer::Impl {
  ServerOptions options;
  ImageFolder folder;
  httplib::Server http;
  int port = 0;
  std::mutex model_mutex, save_mutex;
  std::map<std::string, json> suggestions;  // id -> grasps_to_json, under model_mutex
  std::map<std::string, size_t> rank_of;    // id -> 1-based rank in options.order

  explicit Impl(ServerOptions o) : options(std::move(o)), folder(options.data) {
    if (!options.log) options.log = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
    for (size_t k = 0; k < options.order.size(); ++k)
      if (folder.find(options.order[k].id) && !rank_of.count(options.order[k].id)) rank_of[options.order[k].id] = k + 1;
    std::vector<fs::path> dirs;
    for (const LabelImage& image : folder.images()) dirs.push_back(image.positive.parent_path());
    std::sort(dirs.begin(), dirs.end());
    dirs.erase(std::unique(dirs.begin(), dirs.end()), dirs.end());
    for (const fs::path& d : dirs) remove_stale_temporaries(d);  // what a killed save left
    routes();
  }

  const LabelImage& image_of(const httplib::Request& req) const {
    if (!req.has_param("id")) throw HttpError(400, "expected ?id=IMAGE (an id of /api/images), got none");
    const std::string id = req.get_param_value("id");
    const LabelImage* image = folder.find(id);
    if (!image) throw HttpError(404, str_cat("no image '", printable(id, 80), "' in ", folder.root().string()));
    return *image;
  }

  // Runs a handler: grasp::Error -> 400 / its status, RuntimeFailure and anything else -> 500.
  httplib::Server::Handler guarded(std::function<void(const httplib::Request&, httplib::Response&)> f, int bad = 400) {
    return [f, bad](const httplib::Request& req, httplib::Response& res) {
      try {
        f(req, res);
      } catch (const HttpError& e) {
        send_json(res, {{"error", e.what()}}, e.status);
      } catch (const RuntimeFailure& e) {
        send_json(res, {{"error", e.what()}}, 500);
      } catch (const Error& e) {
        send_json(res, {{"error", e.what()}}, bad);
      } catch (const std::exception& e) {
        send_json(res, {{"error", std::string("internal error: ") + e.what()}}, 500);
      }
    };
  }

  json image_list() const {
    json list = json::array();
    size_t labelled = 0;
    std::vector<const LabelImage*> ordered;
    for (const LabelImage& image : folder.images()) ordered.push_back(&image);
    std::stable_sort(ordered.begin(), ordered.end(), [&](const LabelImage* a, const LabelImage* b) {
      const auto ra = rank_of.find(a->id), rb = rank_of.find(b->id);
      const size_t ka = ra == rank_of.end() ? SIZE_MAX : ra->second, kb = rb == rank_of.end() ? SIZE_MAX : rb->second;
      return ka < kb;
    });
    for (const LabelImage* image : ordered) {
      json e = {{"id", image->id}, {"labelled", ImageFolder::labelled(*image)}, {"depth", !image->depth.empty()}};
      try {
        const Labels l = read_labels(folder, *image);
        e["positives"] = l.positive.size();
        e["negatives"] = l.negative.size();
      } catch (const Error& err) {
        e["error"] = err.what();
      }
      const auto r = rank_of.find(image->id);
      e["rank"] = r == rank_of.end() ? json(nullptr) : json(r->second);
      e["score"] = r == rank_of.end() ? json(nullptr) : json(options.order[r->second - 1].score);
      labelled += e["labelled"].get<bool>();
      list.push_back(e);
    }
    return {{"images", list},
            {"labelled", labelled},
            {"unlabelled", folder.images().size() - labelled},
            {"model", options.model != nullptr},
            {"ordered", !rank_of.empty()}};
  }

  json suggestions_of(const LabelImage& image) {
    if (!options.model) throw HttpError(404, "no model: start grasp label with --checkpoint W for suggestions");
    std::lock_guard<std::mutex> lock(model_mutex);
    const auto it = suggestions.find(image.id);
    if (it != suggestions.end()) return it->second;
    const ImagePixels pixels = read_pixels(image, *options.model);
    app::Frame frame;
    frame.rgb = pixels.rgb;
    frame.depth_m = pixels.depth_m;
    frame.rgb_name = image.rgb.string();
    frame.depth_name = image.depth.string();
    const app::FrameResult r = app::predict_and_plan(*options.model, frame, options.frame);
    return suggestions[image.id] = grasps_to_json(r.predict.grasps);
  }

  void routes() {
    http.set_payload_max_length(options.max_body_bytes);
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      if (!options.token.empty()) {
        const std::string given =
            req.has_header("X-Grasp-Token") ? req.get_header_value("X-Grasp-Token") : req.get_param_value("token");
        if (equal_in_constant_time(given, options.token)) return httplib::Server::HandlerResponse::Unhandled;
        send_json(res, {{"error", "expected the token grasp label printed at start (?token=... in the URL)"}}, 403);
        return httplib::Server::HandlerResponse::Handled;
      }
      if (!loopback_host_header(req.get_header_value("Host"))) {  // a page elsewhere reaching us by DNS rebinding
        send_json(res, {{"error", "expected a loopback Host (127.0.0.1, localhost), got '" +
                                      printable(req.get_header_value("Host"), 80) + "'"}}, 403);
        return httplib::Server::HandlerResponse::Handled;
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });
    const auto asset = [this](const char* type, std::string_view (*text)()) {
      return guarded([type, text](const httplib::Request&, httplib::Response& res) {
        res.set_content(std::string(text()), type);
        res.set_header("Cache-Control", "no-store");
      });
    };
    http.Get("/", asset("text/html; charset=utf-8", page_html));
    http.Get("/page.js", asset("text/javascript; charset=utf-8", page_js));
    http.Get("/page.css", asset("text/css; charset=utf-8", page_css));
    http.Get("/api/images", guarded([this](const httplib::Request&, httplib::Response& res) { send_json(res, image_list()); }));
    http.Get("/api/image", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const LabelImage& image = image_of(req);
      const std::string view = req.has_param("view") ? req.get_param_value("view") : "rgb";
      if (view == "rgb") {
        if (!folder.holds(image.rgb)) throw HttpError(403, image.rgb.string() + " now resolves outside the folder");
        res.set_content(read_bytes(image.rgb), "image/png");
      } else if (view == "depth") {
        if (image.depth.empty()) throw HttpError(404, str_cat(image.id, " has no depth image (", image.id, "d.tiff)"));
        res.set_content(depth_view_png(image.depth), "image/png");
      } else {
        throw HttpError(400, "expected view=rgb or view=depth, got '" + printable(view, 40) + "'");
      }
    }));
    http.Get("/api/labels", guarded([this](const httplib::Request& req, httplib::Response& res) {
      send_json(res, labels_to_json(read_labels(folder, image_of(req))));
    }, 500));  // a label file on disk that does not parse is not the request's fault
    http.Put("/api/labels", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const LabelImage& image = image_of(req);
      Labels labels;
      try {
        labels = labels_from_json(req.body);
      } catch (const Error& e) {
        throw HttpError(400, e.what());
      }
      std::lock_guard<std::mutex> lock(save_mutex);
      const SaveResult saved = save_labels(folder, image, labels);
      json answer = labels_to_json(saved.written);
      answer["backups"] = saved.backups;
      answer["removed"] = saved.removed;
      send_json(res, answer);
    }, 422));
    http.Get("/api/suggestions", guarded([this](const httplib::Request& req, httplib::Response& res) {
      send_json(res, suggestions_of(image_of(req)));
    }, 422));
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      const std::string why = res.status == 404   ? "no such path: " + printable(req.path, 80)
                              : res.status == 413 ? "request body too large"
                                                  : "malformed request";
      send_json(res, {{"error", why}}, res.status);
    });
    http.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
      send_json(res, {{"error", "internal error"}}, 500);
    });
    http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
      if (res.status < 400) return;
      std::string why;
      const json body = json::parse(res.body, nullptr, false);
      if (body.is_object() && body.contains("error") && body["error"].is_string()) why = body["error"].get<std::string>();
      const std::string id = req.has_param("id") ? " id=" + printable(req.get_param_value("id"), 80) : "";
      options.log(str_cat("grasp label: ", res.status, " ", printable(req.method, 10), " ", printable(req.path, 80), id,
                          ": ", printable(why, 300)));
    });
  }
};

LabelServer::LabelServer(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
LabelServer::~LabelServer() { stop(); }

int LabelServer::bind() {
  const ServerOptions& o = impl_->options;
  GRASP_CHECK(o.port >= 0 && o.port <= 65535, "--port: expected 0 (any free port) to 65535, got ", o.port);
  if (o.port == 0) {
    impl_->port = impl_->http.bind_to_any_port(o.host);
    GRASP_RUNTIME_CHECK(impl_->port > 0, "grasp label: cannot listen on ", o.host, " (any port)");
  } else {
    GRASP_RUNTIME_CHECK(impl_->http.bind_to_port(o.host, o.port), "grasp label: cannot listen on ", o.host, ":", o.port,
                        " (in use? --port 0 picks a free one)");
    impl_->port = o.port;
  }
  return impl_->port;
}

void LabelServer::run() {
  GRASP_CHECK(impl_->port > 0, "LabelServer::run: expected bind() first");
  impl_->http.listen_after_bind();
}

void LabelServer::stop() {
  if (impl_->http.is_running()) impl_->http.stop();
}

int LabelServer::port() const { return impl_->port; }

std::string LabelServer::url() const {
  const std::string& host = impl_->options.host;
  const std::string shown = host.find(':') != std::string::npos ? "[" + host + "]" : host;
  return str_cat("http://", shown, ":", impl_->port, "/", impl_->options.token.empty() ? "" : "?token=" + impl_->options.token);
}

size_t LabelServer::image_count() const { return impl_->folder.images().size(); }

size_t LabelServer::labelled_count() const {
  size_t n = 0;
  for (const LabelImage& image : impl_->folder.images()) n += ImageFolder::labelled(image);
  return n;
}

std::string random_token() {
  std::random_device device;
  char hex[33];
  for (int i = 0; i < 4; ++i) std::snprintf(hex + 8 * i, 9, "%08x", static_cast<unsigned>(device()));
  return std::string(hex, 32);
}

}  // namespace grasp::label
