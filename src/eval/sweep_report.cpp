// Reading the sweep's cell folders and writing its tables, paired tests, verdict, CSV and plot.
#include "eval/sweep_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <set>
#include <sstream>

#include "common/check.h"
#include "common/text_file.h"
#include "common/safetensors.h"
#include "eval/stats.h"
#include "eval/visualize.h"

namespace grasp::eval {

namespace fs = std::filesystem;

namespace {

constexpr int kBootstrapResamples = 10000;
constexpr uint64_t kBootstrapSeed = 1;
constexpr double kAlpha = 0.05;

std::string fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}
std::string pct(double fraction) { return fmt("%.1f %%", 100 * fraction); }
std::string points(double fraction) { return fmt("%+.1f", 100 * fraction); }
std::string pval(double p) { return p < 0.001 ? "< 0.001" : fmt("%.3f", p); }

// The paper's Table 2 (REFERENCE.md §7.1), selected on the test images: reference lines only.
const std::vector<std::pair<std::string, std::vector<std::pair<double, double>>>>& paper_lines() {
  static const std::vector<std::pair<std::string, std::vector<std::pair<double, double>>>> lines = {
      {"RGI-NNet (paper)", {{0.1, 92.1348}, {0.3, 96.6292}, {0.5, 97.7528}, {0.7, 94.3820}, {0.9, 95.5056}}},
      {"Mahajan et al. (paper)", {{0.1, 85.3933}, {0.3, 87.6404}, {0.5, 89.8876}, {0.7, 89.8876}, {0.9, 89.8876}}}};
  return lines;
}

// The methods a sweep trains (scripts/sweep_splits.sh --methods), in the order of the tables:
// RGI-NNet first, then the supervised baselines, then the semi-supervised methods.
struct MethodInfo {
  std::string name, label;
  cv::Scalar colour;
  bool supervised;
};
const std::vector<MethodInfo>& methods() {
  static const std::vector<MethodInfo> m = {{"rginnet", "RGI-NNet", {30, 30, 200}, false},
                                            {"ginnet_rgb", "GI-NNet RGB", {200, 110, 30}, true},
                                            {"ginnet_rgbd", "GI-NNet RGB-D", {40, 150, 40}, true},
                                            {"mean_teacher", "Mean teacher RGB-D", {160, 40, 160}, false},
                                            {"self_training", "Self-training RGB-D", {20, 140, 200}, false},
                                            {"synth_pretrain", "Synthetic pretraining RGB-D", {120, 120, 20}, false}};
  return m;
}
int method_rank(const std::string& m) {
  for (size_t i = 0; i < methods().size(); ++i)
    if (methods()[i].name == m) return static_cast<int>(i);
  return static_cast<int>(methods().size());
}
const MethodInfo* method_info(const std::string& m) {
  const int r = method_rank(m);
  return r < static_cast<int>(methods().size()) ? &methods()[static_cast<size_t>(r)] : nullptr;
}
bool supervised(const std::string& m) { return method_info(m) && method_info(m)->supervised; }
std::string method_label(const std::string& m) { return method_info(m) ? method_info(m)->label : m; }
cv::Scalar method_colour(const std::string& m) { return method_info(m) ? method_info(m)->colour : cv::Scalar(90, 90, 90); }
// "rginnet|ginnet_rgb|..." and "rginnet, ginnet_rgb, ... or self_training".
std::string method_names(const std::string& sep, const std::string& last_sep) {
  std::string out;
  for (size_t i = 0; i < methods().size(); ++i)
    out += (i == 0 ? "" : i + 1 == methods().size() ? last_sep : sep) + methods()[i].name;
  return out;
}

// The (start, end) of each training session of a run folder: wall.txt's "START END" lines (seconds).
std::vector<std::pair<double, double>> wall_of(const fs::path& dir) {
  std::ifstream in(dir / "wall.txt");
  std::vector<std::pair<double, double>> spans;
  for (double start, end; in >> start >> end;)
    if (end >= start && start > 0) spans.emplace_back(start, end);
  return spans;
}

double minutes_of(const fs::path& metrics) {
  std::istringstream in(read_text_file(metrics));
  std::string line;
  std::getline(in, line);
  double m = 0;
  while (std::getline(in, line))
    if (!line.empty()) m += std::stod(line.substr(line.rfind(',') + 1)) / 60.0;
  return m;
}

SweepCell read_cell(const fs::path& dir, const std::smatch& m) {
  SweepCell c;
  c.name = dir.filename().string();
  c.fold = std::stoi(m[1]);
  c.fraction = std::stod(m[2]);
  c.method = m[3];
  c.seed = std::stoi(m[4]);
  const fs::path eval_file = dir / "test_eval.json";
  try {
    const auto j = nlohmann::json::parse(read_text_file(eval_file));
    c.images = j.at("images");
    c.correct = j.at("correct");
    for (const auto& img : j.at("per_image")) c.per_image.emplace_back(img.at("id").get<std::string>(), img.at("success").get<bool>());
    c.best_epoch = j.value("epoch", 0);  // the tested checkpoint's epoch (absent before it was recorded)
  } catch (const nlohmann::json::exception& ex) {
    GRASP_FAIL(eval_file.string(), ": expected a grasp evaluation with images, correct and per_image (", ex.what(), ")");
  }
  GRASP_CHECK(static_cast<int>(c.per_image.size()) == c.images, eval_file.string(), ": ", c.images, " images but ",
              c.per_image.size(), " per-image results");
  std::istringstream split(read_text_file(dir / "split.txt"));
  int train = 0, labelled = 0;
  for (std::string line; std::getline(split, line);) {
    train += line.rfind("train ", 0) == 0;
    labelled += line.rfind("labelled ", 0) == 0;
  }
  c.labelled = labelled > 0 ? labelled : train;
  c.minutes = minutes_of(dir / "metrics.csv");
  if (c.best_epoch == 0) {  // an older cell: nothing selects in the sweep, so the last epoch was tested
    std::istringstream metrics(read_text_file(dir / "metrics.csv"));
    std::string line;
    std::getline(metrics, line);
    while (std::getline(metrics, line))
      if (!line.empty()) c.best_epoch = std::stoi(line.substr(0, line.find(',')));
  }
  c.wall = wall_of(dir);
  return c;
}

// Pooled over the (fold, seed) runs of one method at one fraction.
struct Group {
  double fraction = 0;
  std::string method;
  std::vector<const SweepCell*> runs;
  int correct() const { int n = 0; for (auto* r : runs) n += r->correct; return n; }
  int images() const { int n = 0; for (auto* r : runs) n += r->images; return n; }
  double labelled_mean() const { double n = 0; for (auto* r : runs) n += r->labelled; return n / runs.size(); }
  std::vector<double> accuracies() const {
    std::vector<double> a;
    for (auto* r : runs) a.push_back(r->images > 0 ? double(r->correct) / r->images : 0);
    return a;
  }
};

std::vector<Group> groups_of(const std::vector<SweepCell>& cells) {
  std::map<std::pair<double, int>, Group> g;
  for (const auto& c : cells) {
    Group& x = g[{c.fraction, method_rank(c.method)}];
    x.fraction = c.fraction;
    x.method = c.method;
    x.runs.push_back(&c);
  }
  std::vector<Group> out;
  for (auto& [k, v] : g) out.push_back(v);
  return out;
}

// Two methods at one fraction on the same (fold, seed, test image) triples.
struct Comparison {
  double fraction = 0;
  std::string a, b;
  int runs = 0;                         // (fold, seed) runs both have
  std::vector<stats::PairedOutcome> pairs;
  double diff = 0;                      // accuracy(a) - accuracy(b) over the pairs
  stats::McNemar test;
  stats::Interval ci;
  double holm = 1;
  bool significant() const { return holm <= kAlpha; }
};

Comparison compare(const std::vector<SweepCell>& cells, double fraction, const std::string& a, const std::string& b) {
  Comparison c;
  c.fraction = fraction;
  c.a = a;
  c.b = b;
  std::map<std::pair<int, int>, const SweepCell*> of_b;
  for (const auto& x : cells)
    if (x.fraction == fraction && x.method == b) of_b[{x.fold, x.seed}] = &x;
  for (const auto& x : cells) {
    if (x.fraction != fraction || x.method != a || !of_b.count({x.fold, x.seed})) continue;
    const SweepCell& y = *of_b.at({x.fold, x.seed});
    std::map<std::string, bool> hit_b(y.per_image.begin(), y.per_image.end());
    ++c.runs;
    for (const auto& [id, hit] : x.per_image) {
      GRASP_CHECK(hit_b.count(id), "sweep-report: ", x.name, " tests image ", id, " but ", y.name,
                  " does not: cells of one fold must share their test images");
      c.pairs.push_back({"k" + std::to_string(x.fold) + ":" + id, hit, hit_b.at(id)});
    }
  }
  if (c.pairs.empty()) return c;
  std::vector<bool> va, vb;
  double sa = 0, sb = 0;
  for (const auto& p : c.pairs) {
    va.push_back(p.a);
    vb.push_back(p.b);
    sa += p.a;
    sb += p.b;
  }
  c.diff = (sa - sb) / double(c.pairs.size());
  c.test = stats::mcnemar_exact(va, vb);
  c.ci = stats::bootstrap_difference(c.pairs, kBootstrapResamples, kBootstrapSeed);
  return c;
}

// Every pair of methods at every fraction (in table order), Holm-corrected together.
std::vector<Comparison> comparisons_of(const std::vector<SweepCell>& cells, const std::vector<Group>& groups) {
  std::set<double> fractions;
  for (const auto& g : groups) fractions.insert(g.fraction);
  std::vector<Comparison> out;
  for (double f : fractions) {
    std::vector<std::string> ms;
    for (const auto& g : groups)
      if (g.fraction == f) ms.push_back(g.method);
    for (size_t i = 0; i < ms.size(); ++i)
      for (size_t j = i + 1; j < ms.size(); ++j) {
        Comparison c = compare(cells, f, ms[i], ms[j]);
        if (!c.pairs.empty()) out.push_back(std::move(c));
      }
  }
  std::vector<double> p;
  for (const auto& c : out) p.push_back(c.test.p);
  const std::vector<double> adjusted = stats::holm_adjust(p);
  for (size_t i = 0; i < out.size(); ++i) out[i].holm = adjusted[i];
  return out;
}

// The supervised method with the highest accuracy pooled over every fraction ("" when none ran).
std::string best_supervised(const std::vector<Group>& groups) {
  std::map<std::string, std::pair<int, int>> pooled;
  for (const auto& g : groups)
    if (supervised(g.method)) {
      pooled[g.method].first += g.correct();
      pooled[g.method].second += g.images();
    }
  std::string best;
  double best_acc = -1;
  for (const auto& [m, ci] : pooled)
    if (double(ci.first) / ci.second > best_acc) best_acc = double(ci.first) / ci.second, best = m;
  return best;
}

// The hours in which at least one of the intervals was running (their union).
double union_hours(std::vector<std::pair<double, double>> spans) {
  std::sort(spans.begin(), spans.end());
  double total = 0, start = 0, end = -1;
  for (const auto& [s, e] : spans) {
    if (s > end) {
      if (end > start) total += end - start;
      start = s;
      end = e;
    } else {
      end = std::max(end, e);
    }
  }
  if (end > start) total += end - start;
  return total / 3600.0;
}

std::string verdict_of(const Sweep& sweep, const std::vector<Comparison>& cmp) {
  std::set<int> folds, seeds;
  for (const auto& c : sweep.cells) folds.insert(c.fold), seeds.insert(c.seed);
  const std::string over = str_cat(sweep.cells.size(), " finished cells over ", folds.size(),
                                   folds.size() == 1 ? " fold" : " folds", " and ", seeds.size(),
                                   seeds.size() == 1 ? " label draw" : " label draws");
  std::string v = sweep.protocol == "paper" ? "Verdict (PAPER PROTOCOL, not comparable with honest runs; " + over + "): "
                                            : "Verdict (honest protocol, " + over + "): ";
  if (cmp.empty()) return v + "no two methods share a finished (fold, seed) run yet, so nothing is compared.\n";
  v += std::to_string(cmp.size()) + " paired comparisons (McNemar's exact test, Holm-corrected, alpha 0.05). ";
  std::vector<const Comparison*> sig;
  for (const auto& c : cmp)
    if (c.significant()) sig.push_back(&c);
  auto describe = [](const Comparison& c) {
    return method_label(c.a) + " - " + method_label(c.b) + " at fraction " + fmt("%g", c.fraction) + ": " +
           points(c.diff) + " points (95 % bootstrap interval " + points(c.ci.lo) + " to " + points(c.ci.hi) +
           ", " + std::to_string(c.pairs.size()) + " paired test outcomes, Holm p " + pval(c.holm) + ")";
  };
  if (sig.empty()) {
    const Comparison* largest = &cmp.front();
    for (const auto& c : cmp)
      if (std::abs(c.diff) > std::abs(largest->diff)) largest = &c;
    v += "No difference is significant. The largest is " + describe(*largest) + ".";
  } else {
    v += std::to_string(sig.size()) + (sig.size() == 1 ? " difference is" : " differences are") + " significant: ";
    for (size_t i = 0; i < sig.size(); ++i) v += (i ? "; " : "") + describe(*sig[i]);
    v += ". Every other difference is within chance.";
  }
  return v + "\n";
}

// Axes of one panel: a frame, horizontal grid lines every `step` (labelled with `unit`), fraction ticks.
struct Panel {
  cv::Mat& img;
  cv::Rect r;
  double lo, hi;
  cv::Point at(double f, double v) const {
    return {r.x + static_cast<int>(std::lround(f * r.width)),
            r.y + r.height - static_cast<int>(std::lround((v - lo) / (hi - lo) * r.height))};
  }
};

void put(cv::Mat& img, const std::string& s, cv::Point at, double scale, cv::Scalar c) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

void axes(const Panel& p, double step, const std::string& title, const std::string& xlabel) {
  const cv::Scalar ink(80, 80, 80), grid(230, 230, 230);
  for (double v = p.lo; v <= p.hi + 1e-9; v += step) {
    cv::line(p.img, p.at(0, v), p.at(1, v), std::abs(v) < 1e-9 ? cv::Scalar(150, 150, 150) : grid, 1);
    put(p.img, fmt("%+.0f", v).substr(p.lo >= 0 ? 1 : 0), {p.r.x - 42, p.at(0, v).y + 4}, 0.4, ink);
  }
  for (int i = 0; i <= 10; ++i) {
    const int x = p.at(i / 10.0, p.lo).x;
    cv::line(p.img, {x, p.r.y + p.r.height}, {x, p.r.y + p.r.height + 4}, ink, 1);
    put(p.img, fmt("%.1f", i / 10.0), {x - 10, p.r.y + p.r.height + 18}, 0.4, ink);
  }
  cv::rectangle(p.img, p.r, cv::Scalar(190, 190, 190), 1);
  put(p.img, xlabel, {p.r.x + 150, p.r.y + p.r.height + 36}, 0.42, ink);
  put(p.img, title, {p.r.x, p.r.y - 12}, 0.45, cv::Scalar(30, 30, 30));
}

// A point with a vertical interval bar, in percent.
void point_with_bar(const Panel& p, double f, double v, double lo, double hi, cv::Scalar c, int dx) {
  cv::Point a = p.at(f, v), l = p.at(f, lo), h = p.at(f, hi);
  a.x += dx, l.x += dx, h.x += dx;
  cv::line(p.img, l, h, c, 1, cv::LINE_AA);
  cv::line(p.img, {l.x - 4, l.y}, {l.x + 4, l.y}, c, 1);
  cv::line(p.img, {h.x - 4, h.y}, {h.x + 4, h.y}, c, 1);
  cv::circle(p.img, a, 4, c, cv::FILLED, cv::LINE_AA);
}

cv::Mat plot(const Sweep& sweep, const std::vector<Group>& groups, const std::vector<Comparison>& cmp) {
  const int w = 960, h = 900, x0 = 80, pw = 560;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar ink(80, 80, 80);
  if (sweep.protocol == "paper")
    put(img, "PAPER PROTOCOL: VQ-VAE pretrained on the test images, epoch selected on them", {x0, 22}, 0.5, {0, 0, 200});
  size_t most_runs = 0, least_runs = SIZE_MAX;
  for (const auto& g : groups) most_runs = std::max(most_runs, g.runs.size()), least_runs = std::min(least_runs, g.runs.size());
  const std::string runs = least_runs == most_runs ? std::to_string(most_runs)
                                                   : std::to_string(least_runs) + "-" + std::to_string(most_runs);
  const Panel top{img, {x0, 60, pw, 400}, 0, 100};
  axes(top, 20, "test accuracy pooled over " + runs + " (fold, seed) runs a point; bars: Wilson 95 % interval",
       "labelled fraction of the training images");
  int legend_y = 70;
  auto legend = [&](const std::string& s, cv::Scalar c, bool dashed) {
    const int lx = x0 + pw + 20;
    if (dashed)
      for (int x = 0; x < 24; x += 8) cv::line(img, {lx + x, legend_y}, {lx + x + 4, legend_y}, c, 2);
    else
      cv::line(img, {lx, legend_y}, {lx + 24, legend_y}, c, 2, cv::LINE_AA);
    put(img, s, {lx + 32, legend_y + 5}, 0.45, c);
    legend_y += 22;
  };
  std::map<int, std::vector<const Group*>> by_method;
  for (const auto& g : groups) by_method[method_rank(g.method)].push_back(&g);
  for (const auto& [rank, gs] : by_method) {
    const cv::Scalar c = method_colour(gs.front()->method);
    const int dx = (rank - 1) * 6;  // side by side, so that the bars do not hide each other
    for (size_t i = 0; i < gs.size(); ++i) {
      const double acc = double(gs[i]->correct()) / gs[i]->images();
      const stats::Interval ci = stats::wilson(gs[i]->correct(), gs[i]->images());
      if (i > 0) {
        cv::Point a = top.at(gs[i - 1]->fraction, 100.0 * gs[i - 1]->correct() / gs[i - 1]->images()), b = top.at(gs[i]->fraction, 100 * acc);
        a.x += dx, b.x += dx;
        cv::line(img, a, b, c, 2, cv::LINE_AA);
      }
      point_with_bar(top, gs[i]->fraction, 100 * acc, 100 * ci.lo, 100 * ci.hi, c, dx);
    }
    legend(method_label(gs.front()->method) + " (ours)", c, false);
  }
  legend_y += 10;
  put(img, "reference, not ours:", {x0 + pw + 20, legend_y}, 0.42, ink);
  legend_y += 20;
  const cv::Scalar ref_colours[] = {{120, 60, 160}, {140, 140, 140}};
  for (size_t k = 0; k < paper_lines().size(); ++k) {
    const auto& [name, pts] = paper_lines()[k];
    for (size_t i = 1; i < pts.size(); ++i) {
      const cv::Point a = top.at(pts[i - 1].first, pts[i - 1].second), b = top.at(pts[i].first, pts[i].second);
      const double len = std::hypot(b.x - a.x, b.y - a.y);
      for (double t = 0; t < len; t += 10)
        cv::line(img, a + (b - a) * (t / len), a + (b - a) * (std::min(t + 5, len) / len), ref_colours[k], 1, cv::LINE_AA);
    }
    legend(name, ref_colours[k], true);
  }
  put(img, "(paper: 89 test images,", {x0 + pw + 20, legend_y + 4}, 0.38, ink);
  put(img, " epoch selected on them)", {x0 + pw + 20, legend_y + 20}, 0.38, ink);

  const std::string base = best_supervised(groups);
  double reach = 20;  // the panel's half-height in points: every interval fits, in steps of 20
  for (const auto& c : cmp)
    if (c.a == base || c.b == base) reach = std::max({reach, 100 * std::abs(c.ci.lo), 100 * std::abs(c.ci.hi)});
  reach = std::min(100.0, 20 * std::ceil(reach / 20 - 1e-9));
  const Panel bottom{img, {x0, 560, pw, 260}, -reach, reach};
  axes(bottom, 20, base.empty() ? "paired difference (no supervised baseline ran)"
                                : "paired difference to " + method_label(base) + " (points); bars: bootstrap 95 %",
       "labelled fraction of the training images");
  for (const auto& c : cmp) {
    if (base.empty() || (c.a != base && c.b != base)) continue;
    const bool flip = c.a == base;  // plot other - base
    const std::string other = flip ? c.b : c.a;
    const double d = flip ? -c.diff : c.diff, lo = flip ? -c.ci.hi : c.ci.lo, hi = flip ? -c.ci.lo : c.ci.hi;
    auto clamp = [&](double v) { return std::clamp(100 * v, bottom.lo, bottom.hi); };
    point_with_bar(bottom, c.fraction, clamp(d), clamp(lo), clamp(hi), method_colour(other), (method_rank(other) - 1) * 6);
    if (c.significant()) put(img, "*", bottom.at(c.fraction, clamp(hi)) + cv::Point(-4, -4), 0.6, method_colour(other));
  }
  put(img, "* significant at 0.05 (McNemar, Holm-corrected)", {x0, 870}, 0.4, ink);
  return img;
}

}  // namespace

Sweep read_sweep(const fs::path& given) {
  Sweep s;
  GRASP_CHECK(fs::is_directory(given), "sweep-report: expected a sweep folder (the OUT of scripts/sweep_splits.sh, ",
              "or its cells/ folder), got '", given.string(), "'");
  const fs::path normal = given.lexically_normal();
  const bool is_cells = normal.filename() == "cells" || (normal.filename().empty() && normal.parent_path().filename() == "cells");
  s.out = is_cells ? (normal.filename().empty() ? normal.parent_path() : normal).parent_path() : given;
  if (s.out.empty()) s.out = ".";
  const fs::path dir = s.out / "cells";
  GRASP_CHECK(fs::is_directory(dir), "sweep-report: ", given.string(), " has no cells/ folder (expected the OUT of ",
              "scripts/sweep_splits.sh, or its cells/ folder)");
  if (fs::exists(s.out / "sweep_protocol.txt")) {
    std::istringstream in(read_text_file(s.out / "sweep_protocol.txt"));
    std::getline(in, s.stamp);
    std::smatch m;
    GRASP_CHECK(std::regex_search(s.stamp, m, std::regex("^protocol (honest|paper)")), (s.out / "sweep_protocol.txt").string(),
                ": expected 'protocol honest|paper, ...', got '", s.stamp, "'");
    s.protocol = m[1];
  }
  const std::regex name_re("k([1-9][0-9]*)_f([0-9]*\\.?[0-9]+)_(" + method_names("|", "|") + ")_s([1-9][0-9]*)");
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_directory()) continue;
    const std::string name = e.path().filename().string();
    std::smatch m;
    GRASP_CHECK(std::regex_match(name, m, name_re), "sweep-report: ", e.path().string(), ": a cell folder is named ",
                "kK_fF_METHOD_sS (fold K, labelled fraction F, METHOD ", method_names(", ", " or "), ", seed S), ",
                "e.g. k1_f0.1_rginnet_s1");
    if (!fs::exists(e.path() / "test_eval.json")) continue;  // still training
    s.cells.push_back(read_cell(e.path(), m));
  }
  std::sort(s.cells.begin(), s.cells.end(), [](const SweepCell& a, const SweepCell& b) {
    return std::make_tuple(a.fraction, method_rank(a.method), a.seed, a.fold) <
           std::make_tuple(b.fraction, method_rank(b.method), b.seed, b.fold);
  });
  if (fs::is_directory(s.out / "vqvae"))
    for (const auto& e : fs::directory_iterator(s.out / "vqvae"))
      if (e.is_directory() && fs::exists(e.path() / "test_eval.json")) {  // finished, as the cells counted
        s.vqvae_minutes += minutes_of(e.path() / "metrics.csv");
        for (const auto& w : wall_of(e.path())) s.pretraining_wall.push_back(w);
      }
  if (const fs::path synth = s.out / "synth" / "pretrain"; fs::exists(synth / "test_eval.json")) {
    s.synth_minutes = minutes_of(synth / "metrics.csv");
    for (const auto& w : wall_of(synth)) s.pretraining_wall.push_back(w);
  }
  return s;
}

namespace {

std::string markdown(const Sweep& sweep, const std::vector<Group>& groups, const std::vector<Comparison>& cmp,
                     const std::string& verdict) {
  const auto& cells = sweep.cells;
  const bool paper = sweep.protocol == "paper";
  std::string md = paper ? "# PAPER PROTOCOL split-ratio sweep (" + sweep.out.string() +
                               "): the VQ-VAE pretrained on every image, test images included, and each cell's epoch "
                               "selected on its test images; never pool these rows with honest ones\n\n"
                         : "# Split-ratio sweep (" + sweep.out.string() + "): honest protocol\n\n";
  if (!sweep.stamp.empty()) md += "`" + sweep.stamp + "`. ";
  md += "Every cell trains on its fold's training side with the labelled fraction and seed in its name and is tested "
        "once on the fold's test images";
  md += paper ? " (its epoch selected on them).\n\n" : " (the last epoch: nothing is selected).\n\n";

  md += "## Accuracy per method and fraction\n\nPooled over the (fold, seed) runs: correct / tested with the Wilson 95 % "
        "interval; mean +- sample std of the runs' accuracies (n/a for one run).\n\n"
        "| fraction | labelled images (mean) | method | runs | correct / tested | accuracy | Wilson 95 % | mean +- std |\n"
        "|---:|---:|---|---:|---:|---:|---|---:|\n";
  for (const auto& g : groups) {
    const auto acc = g.accuracies();
    const stats::Interval ci = stats::wilson(g.correct(), g.images());
    const double sd = stats::sample_sd(acc);
    md += "| " + fmt("%g", g.fraction) + " | " + fmt("%.1f", g.labelled_mean()) + " | " + method_label(g.method) + " | " +
          std::to_string(g.runs.size()) + " | " + std::to_string(g.correct()) + "/" + std::to_string(g.images()) + " | " +
          pct(double(g.correct()) / g.images()) + " | " + pct(ci.lo) + " - " + pct(ci.hi) + " | " +
          pct(stats::mean(acc)) + " +- " + (std::isnan(sd) ? std::string("n/a") : pct(sd)) + " |\n";
  }

  md += "\n## Paired comparisons\n\nA - B on the same test images, folds and label draws: the difference in accuracy "
        "(points), the discordant pairs (A right and B wrong / the reverse), McNemar's exact two-sided p, a bootstrap "
        "95 % interval of the difference (" + std::to_string(kBootstrapResamples) + " resamples of the test images, "
        "seed " + std::to_string(kBootstrapSeed) + ") and Holm's adjusted p over the " + std::to_string(cmp.size()) +
        " comparisons of this table.\n\n"
        "| fraction | A | B | runs | pairs | A - B | discordant | McNemar p | bootstrap 95 % | Holm p | significant |\n"
        "|---:|---|---|---:|---:|---:|---:|---:|---|---:|---|\n";
  for (const auto& c : cmp)
    md += "| " + fmt("%g", c.fraction) + " | " + method_label(c.a) + " | " + method_label(c.b) + " | " +
          std::to_string(c.runs) + " | " + std::to_string(c.pairs.size()) + " | " + points(c.diff) + " | " +
          std::to_string(c.test.a_only) + " / " + std::to_string(c.test.b_only) + " | " + pval(c.test.p) + " | " +
          points(c.ci.lo) + " to " + points(c.ci.hi) + " | " + pval(c.holm) + " | " + (c.significant() ? "yes" : "no") + " |\n";
  md += "\n## Verdict\n\n" + verdict;

  md += "\n## Every cell\n\n| fold | fraction | labelled images | method | seed | test correct | accuracy | best epoch | training min |\n"
        "|---:|---:|---:|---|---:|---:|---:|---:|---:|\n";
  double cell_minutes = 0;
  std::vector<std::pair<double, double>> spans = sweep.pretraining_wall;
  for (const auto& c : cells) {
    md += "| " + std::to_string(c.fold) + " | " + fmt("%g", c.fraction) + " | " + std::to_string(c.labelled) + " | " +
          method_label(c.method) + " | " + std::to_string(c.seed) + " | " + std::to_string(c.correct) + "/" +
          std::to_string(c.images) + " | " + pct(c.images ? double(c.correct) / c.images : 0) + " | " +
          std::to_string(c.best_epoch) + " | " + fmt("%.1f", c.minutes) + " |\n";
    cell_minutes += c.minutes;
    spans.insert(spans.end(), c.wall.begin(), c.wall.end());
  }
  const double wall = union_hours(spans);
  md += "\nCompute: " + fmt("%.1f", cell_minutes / 60) + " cell-hours in " + std::to_string(cells.size()) +
        " cells and " + fmt("%.1f", sweep.vqvae_minutes / 60) + " in the VQ-VAE pretraining" +
        (sweep.synth_minutes > 0 ? ", " + fmt("%.1f", sweep.synth_minutes / 60) + " in the synthetic pretraining" : "") +
        " (the epochs' seconds of every metrics.csv); " + (wall > 0 ? fmt("%.1f", wall) + " wall-hours in which at least one of them ran (wall.txt)"
                                            : std::string("wall-hours not recorded (no wall.txt)")) + ".\n";

  md += "\nFor reference only, not ours (the paper's Table 2: 89 test images, the epoch selected on them):\n\n"
        "| fraction | RGI-NNet (paper) | Mahajan et al. (paper) |\n|---:|---:|---:|\n";
  for (size_t i = 0; i < paper_lines()[0].second.size(); ++i)
    md += "| " + fmt("%g", paper_lines()[0].second[i].first) + " | " + fmt("%.1f %%", paper_lines()[0].second[i].second) +
          " | " + fmt("%.1f %%", paper_lines()[1].second[i].second) + " |\n";
  return md;
}

}  // namespace

SweepReport write_sweep_report(const Sweep& sweep, const fs::path& dir) {
  fs::create_directories(dir);
  std::string csv = "protocol,fold,fraction,labelled_images,method,seed,test_correct,test_images,accuracy,best_epoch,"
                    "training_minutes\n";
  for (const auto& c : sweep.cells)
    csv += sweep.protocol + "," + std::to_string(c.fold) + "," + fmt("%g", c.fraction) + "," + std::to_string(c.labelled) +
           "," + c.method + "," + std::to_string(c.seed) + "," + std::to_string(c.correct) + "," + std::to_string(c.images) +
           "," + fmt("%.2f", c.images ? 100.0 * c.correct / c.images : 0) + "," + std::to_string(c.best_epoch) + "," +
           fmt("%.1f", c.minutes) + "\n";
  // The groups and the paired tests (their bootstraps) once, for the tables, the verdict and the plot.
  const auto groups = groups_of(sweep.cells);
  const auto cmp = comparisons_of(sweep.cells, groups);
  const std::string verdict = verdict_of(sweep, cmp);
  SweepReport r;
  r.markdown = markdown(sweep, groups, cmp, verdict);
  r.written = {dir / "sweep.md", dir / "sweep.csv", dir / "verdict.md", dir / "sweep.png"};
  write_file_atomic(r.written[0], r.markdown.data(), r.markdown.size());
  write_file_atomic(r.written[1], csv.data(), csv.size());
  write_file_atomic(r.written[2], verdict.data(), verdict.size());
  write_image(r.written[3], plot(sweep, groups, cmp));
  return r;
}

}  // namespace grasp::eval
