// Reading the sweep's cell folders and writing its table, CSV and plot.
#include "eval/sweep_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <sstream>

#include "common/check.h"
#include "common/safetensors.h"
#include "eval/visualize.h"

namespace grasp::eval {

namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  GRASP_CHECK(in.good(), p.string(), ": cannot read");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The paper's Table 2 (REFERENCE.md §7.1), selected on the test images: reference lines only.
const std::vector<std::pair<std::string, std::vector<std::pair<double, double>>>>& paper_lines() {
  static const std::vector<std::pair<std::string, std::vector<std::pair<double, double>>>> lines = {
      {"RGI-NNet (paper)", {{0.1, 92.1348}, {0.3, 96.6292}, {0.5, 97.7528}, {0.7, 94.3820}, {0.9, 95.5056}}},
      {"Mahajan et al. (paper)", {{0.1, 85.3933}, {0.3, 87.6404}, {0.5, 89.8876}, {0.7, 89.8876}, {0.9, 89.8876}}}};
  return lines;
}

std::string method_label(const std::string& m) {
  if (m == "rginnet") return "RGI-NNet";
  if (m == "ginnet_rgb") return "GI-NNet RGB";
  if (m == "ginnet_rgbd") return "GI-NNet RGB-D";
  return m;
}

struct Group {
  double fraction = 0;
  std::string method;
  int labelled = 0;
  std::vector<double> acc;  // percent
  double mean() const {
    double s = 0;
    for (double a : acc) s += a;
    return acc.empty() ? 0 : s / double(acc.size());
  }
  double sd() const {
    if (acc.size() < 2) return 0;
    const double m = mean();
    double ss = 0;
    for (double a : acc) ss += (a - m) * (a - m);
    return std::sqrt(ss / double(acc.size() - 1));
  }
};

std::vector<Group> groups_of(const std::vector<SweepCell>& cells) {
  std::map<std::pair<double, std::string>, Group> g;
  for (const auto& c : cells) {
    Group& x = g[{c.fraction, c.method}];
    x.fraction = c.fraction;
    x.method = c.method;
    x.labelled = c.labelled;
    x.acc.push_back(c.images > 0 ? 100.0 * c.correct / c.images : 0);
  }
  std::vector<Group> out;
  for (auto& [k, v] : g) out.push_back(v);
  return out;
}

cv::Scalar method_colour(const std::string& m) {
  if (m == "rginnet") return {30, 30, 200};
  if (m == "ginnet_rgb") return {200, 110, 30};
  if (m == "ginnet_rgbd") return {40, 150, 40};
  return {90, 90, 90};
}

cv::Mat plot(const std::vector<Group>& groups) {
  const int w = 900, h = 520, x0 = 80, y0 = 40, pw = 560, ph = 420;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  auto px = [&](double f, double acc) {
    return cv::Point(x0 + static_cast<int>(std::lround(f * pw)), y0 + ph - static_cast<int>(std::lround(acc / 100.0 * ph)));
  };
  const cv::Scalar ink(80, 80, 80), grid(230, 230, 230);
  auto put = [&](const std::string& s, cv::Point at, double scale, cv::Scalar c) {
    cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
  };
  for (int a = 0; a <= 100; a += 20) {
    cv::line(img, px(0, a), px(1, a), grid, 1);
    put(std::to_string(a) + " %", {x0 - 50, px(0, a).y + 4}, 0.4, ink);
  }
  for (int i = 0; i <= 10; ++i) {
    const double f = i / 10.0;
    cv::line(img, {px(f, 0).x, y0 + ph}, {px(f, 0).x, y0 + ph + 4}, ink, 1);
    char t[8];
    std::snprintf(t, sizeof t, "%.1f", f);
    put(t, {px(f, 0).x - 10, y0 + ph + 18}, 0.4, ink);
  }
  cv::rectangle(img, {x0, y0}, {x0 + pw, y0 + ph}, cv::Scalar(190, 190, 190), 1);
  put("labelled fraction of the training images", {x0 + 120, y0 + ph + 40}, 0.45, ink);
  put("test accuracy (rectangle metric), ours: mean +- std over seeds", {x0, y0 - 14}, 0.5, cv::Scalar(30, 30, 30));
  int legend_y = y0 + 10;
  auto legend = [&](const std::string& s, cv::Scalar c, bool dashed) {
    if (dashed)
      for (int x = 0; x < 24; x += 8) cv::line(img, {x0 + pw + 20 + x, legend_y}, {x0 + pw + 24 + x, legend_y}, c, 2);
    else
      cv::line(img, {x0 + pw + 20, legend_y}, {x0 + pw + 44, legend_y}, c, 2, cv::LINE_AA);
    put(s, {x0 + pw + 52, legend_y + 5}, 0.45, c);
    legend_y += 22;
  };
  std::map<std::string, std::vector<const Group*>> by_method;
  for (const auto& g : groups) by_method[g.method].push_back(&g);
  for (const auto& [m, gs] : by_method) {
    const cv::Scalar c = method_colour(m);
    for (size_t i = 0; i < gs.size(); ++i) {
      const cv::Point p = px(gs[i]->fraction, gs[i]->mean());
      if (i > 0) cv::line(img, px(gs[i - 1]->fraction, gs[i - 1]->mean()), p, c, 2, cv::LINE_AA);
      cv::circle(img, p, 4, c, cv::FILLED, cv::LINE_AA);
      const double sd = gs[i]->sd();
      if (sd > 0) {
        const cv::Point lo = px(gs[i]->fraction, gs[i]->mean() - sd), hi = px(gs[i]->fraction, gs[i]->mean() + sd);
        cv::line(img, lo, hi, c, 1, cv::LINE_AA);
        cv::line(img, {lo.x - 4, lo.y}, {lo.x + 4, lo.y}, c, 1);
        cv::line(img, {hi.x - 4, hi.y}, {hi.x + 4, hi.y}, c, 1);
      }
    }
    legend(method_label(m) + " (ours)", c, false);
  }
  legend_y += 10;
  put("reference, not ours:", {x0 + pw + 20, legend_y}, 0.42, ink);
  legend_y += 20;
  const cv::Scalar ref_colours[] = {{120, 60, 160}, {140, 140, 140}};
  for (size_t k = 0; k < paper_lines().size(); ++k) {
    const auto& [name, pts] = paper_lines()[k];
    for (size_t i = 1; i < pts.size(); ++i) {
      const cv::Point a = px(pts[i - 1].first, pts[i - 1].second), b = px(pts[i].first, pts[i].second);
      const double len = std::hypot(b.x - a.x, b.y - a.y);
      for (double t = 0; t < len; t += 10) {
        const double t1 = std::min(t + 5, len);
        cv::line(img, a + (b - a) * (t / len), a + (b - a) * (t1 / len), ref_colours[k], 1, cv::LINE_AA);
      }
    }
    legend(name, ref_colours[k], true);
  }
  put("(paper: 89 test images,", {x0 + pw + 20, legend_y + 4}, 0.38, ink);
  put(" epoch selected on them)", {x0 + pw + 20, legend_y + 20}, 0.38, ink);
  return img;
}

}  // namespace

std::vector<SweepCell> read_sweep_cells(const fs::path& out) {
  std::vector<SweepCell> cells;
  const fs::path dir = out / "cells";
  if (!fs::is_directory(dir)) return cells;
  const std::regex name_re(R"(f([0-9.]+)_([a-z_]+)_s([0-9]+))");
  for (const auto& e : fs::directory_iterator(dir)) {
    std::smatch m;
    const std::string name = e.path().filename().string();
    if (!e.is_directory() || !std::regex_match(name, m, name_re) || !fs::exists(e.path() / "test_eval.json")) continue;
    SweepCell c;
    c.name = name;
    c.fraction = std::stod(m[1]);
    c.method = m[2];
    c.seed = std::stoi(m[3]);
    try {
      const auto j = nlohmann::json::parse(slurp(e.path() / "test_eval.json"));
      c.images = j.at("images");
      c.correct = j.at("correct");
    } catch (const nlohmann::json::exception& ex) {
      GRASP_FAIL((e.path() / "test_eval.json").string(), ": expected a grasp evaluation with images and correct (", ex.what(), ")");
    }
    std::istringstream split(slurp(e.path() / "split.txt"));
    int train = 0, labelled = 0;
    for (std::string line; std::getline(split, line);) {
      train += line.rfind("train ", 0) == 0;
      labelled += line.rfind("labelled ", 0) == 0;
    }
    c.labelled = labelled > 0 ? labelled : train;
    std::istringstream metrics(slurp(e.path() / "metrics.csv"));
    std::string line;
    std::getline(metrics, line);
    while (std::getline(metrics, line)) {
      if (line.empty()) continue;
      c.best_epoch = std::stoi(line.substr(0, line.find(',')));
      c.minutes += std::stod(line.substr(line.rfind(',') + 1)) / 60.0;
    }
    std::istringstream log(slurp(e.path() / "train.log"));
    const std::regex best_re(R"(^epoch ([0-9]+): .* best$)");
    for (std::string l; std::getline(log, l);)
      if (std::regex_match(l, m, best_re)) c.best_epoch = std::stoi(m[1]);
    cells.push_back(c);
  }
  std::sort(cells.begin(), cells.end(), [](const SweepCell& a, const SweepCell& b) {
    return std::tie(a.fraction, a.method, a.seed) < std::tie(b.fraction, b.method, b.seed);
  });
  return cells;
}

std::string write_sweep_report(const fs::path& out, const std::vector<SweepCell>& cells) {
  std::string csv = "fraction,labelled_images,method,seed,test_correct,test_images,accuracy,best_epoch,training_minutes\n";
  std::string md = "# Split-ratio sweep (" + out.string() + ")\n\nEvery cell, evaluated once on the fixed test split:\n\n"
                   "| fraction | labelled images | method | seed | test correct | accuracy | best epoch | training min |\n"
                   "|---:|---:|---|---:|---:|---:|---:|---:|\n";
  char buf[512];
  for (const auto& c : cells) {
    const double acc = c.images > 0 ? 100.0 * c.correct / c.images : 0;
    std::snprintf(buf, sizeof buf, "%g,%d,%s,%d,%d,%d,%.2f,%d,%.1f\n", c.fraction, c.labelled, c.method.c_str(), c.seed,
                  c.correct, c.images, acc, c.best_epoch, c.minutes);
    csv += buf;
    std::snprintf(buf, sizeof buf, "| %g | %d | %s | %d | %d/%d | %.1f %% | %d | %.1f |\n", c.fraction, c.labelled,
                  method_label(c.method).c_str(), c.seed, c.correct, c.images, acc, c.best_epoch, c.minutes);
    md += buf;
  }
  const auto groups = groups_of(cells);
  md += "\nMean +- sample std over seeds:\n\n| fraction | labelled images | method | seeds | accuracy |\n|---:|---:|---|---:|---:|\n";
  for (const auto& g : groups) {
    std::snprintf(buf, sizeof buf, "| %g | %d | %s | %zu | %.1f %% +- %.1f %% |\n", g.fraction, g.labelled,
                  method_label(g.method).c_str(), g.acc.size(), g.mean(), g.sd());
    md += buf;
  }
  md += "\nFor reference only, not ours (the paper's Table 2: 89 test images, the epoch selected on them):\n\n"
        "| fraction | RGI-NNet (paper) | Mahajan et al. (paper) |\n|---:|---:|---:|\n";
  for (size_t i = 0; i < paper_lines()[0].second.size(); ++i) {
    std::snprintf(buf, sizeof buf, "| %g | %.1f %% | %.1f %% |\n", paper_lines()[0].second[i].first,
                  paper_lines()[0].second[i].second, paper_lines()[1].second[i].second);
    md += buf;
  }
  write_file_atomic(out / "sweep.csv", csv.data(), csv.size());
  write_file_atomic(out / "sweep.md", md.data(), md.size());
  write_image(out / "sweep.png", plot(groups));
  return md;
}

}  // namespace grasp::eval
