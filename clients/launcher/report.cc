#include "report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace ilot::launcher {

void RunRecord::Add(const Sample& s, const std::string& stop_reason) {
  const bool was = !samples.empty() && samples.back().stop;
  if (s.stop && !was) stops.push_back(Stop{s.t_s, 0, stop_reason});
  if (s.stop && !stops.empty()) {
    stops.back().duration_s = s.t_s - stops.back().t_s;
    if (stops.back().reason.empty()) stops.back().reason = stop_reason;
  }
  samples.push_back(s);
}

void RunRecord::Finish(double t_s) {
  if (!samples.empty() && samples.back().stop && !stops.empty()) {
    stops.back().duration_s = t_s - stops.back().t_s;
  }
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
}

Summary Summarise(const RunRecord& r) {
  Summary s;
  s.min_separation_m = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    const Sample& a = r.samples[i];
    s.min_separation_m = std::min(s.min_separation_m, a.separation_m);
    if (i + 1 == r.samples.size()) break;
    const double dt = r.samples[i + 1].t_s - a.t_s;
    if (a.stop) {
      s.stopped_s += dt;
    } else if (a.override_ < 0.999) {
      s.reduced_speed_s += dt;
    }
  }
  s.p50_ms = Quantile(r.latency_ms, 0.50);
  s.p95_ms = Quantile(r.latency_ms, 0.95);
  s.p99_ms = Quantile(r.latency_ms, 0.99);
  s.max_ms = Quantile(r.latency_ms, 1.0);
  return s;
}

namespace {
std::string Sep(double v) { return std::isfinite(v) ? absl::StrFormat("%.3f m", v) : "none seen"; }
std::string JsonNum(double v) { return std::isfinite(v) ? absl::StrFormat("%.4f", v) : "null"; }
std::string JsonStr(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) < 0x20) {
      o += ' ';
      continue;
    }
    o += c;
  }
  return o + "\"";
}
}  // namespace

std::string ReportText(const RunRecord& r, const Summary& s, const std::string& png_path) {
  std::string o;
  o += absl::StrFormat("== ilot up report: %s (%.1f s%s)\n", r.scenario, r.duration_s,
                       r.interrupted ? ", interrupted" : "");
  o += absl::StrFormat("LUT              %s (%s, %.1f s)\n", r.lut,
                       r.lut_cached ? "cached" : "built by lut-job", r.lut_seconds);
  o += absl::StrFormat("missions done    %d of %d (last: %s%s)\n", r.missions_done,
                       r.missions_submitted, r.mission_state,
                       r.mission_reason.empty() ? "" : ", " + r.mission_reason);
  o += absl::StrFormat("tasks done       %d of %d\n", r.tasks_done, r.tasks_total);
  std::string cycles;
  double sum = 0;
  for (double c : r.cycle_times_s) {
    cycles += absl::StrFormat("%s%.2f", cycles.empty() ? "" : " ", c);
    sum += c;
  }
  o += absl::StrFormat(
      "cycle times      %s%s\n", cycles.empty() ? "-" : cycles + " s",
      r.cycle_times_s.empty()
          ? ""
          : absl::StrFormat(" (mean %.2f s)", sum / static_cast<double>(r.cycle_times_s.size())));
  o += absl::StrFormat("min separation   %s (human to the robot's nearest control point)\n",
                       Sep(s.min_separation_m));
  o += absl::StrFormat("reduced speed    %.1f s (override < 1, not stopped)\n", s.reduced_speed_s);
  o += absl::StrFormat("stopped          %.1f s in %zu protective stops\n", s.stopped_s,
                       r.stops.size());
  std::map<std::string, std::pair<int, double>> by_reason;
  for (const Stop& st : r.stops) {
    auto& e = by_reason[st.reason.empty() ? "(no reason)" : st.reason];
    ++e.first;
    e.second += st.duration_s;
  }
  for (const auto& [reason, e] : by_reason) {
    o += absl::StrFormat("  stop %-24s x%d, %.1f s\n", reason, e.first, e.second);
  }
  if (!r.holds.empty()) {
    std::map<std::string, int> holds;
    for (const std::string& h : r.holds) {
      const std::size_t colon = h.find(": ");
      ++holds[colon == std::string::npos ? h : h.substr(colon + 2)];
    }
    o += absl::StrFormat("mission holds    %zu\n", r.holds.size());
    for (const auto& [why, n] : holds) o += absl::StrFormat("  hold x%-3d %s\n", n, why);
  }
  o += absl::StrFormat(
      "latency          p50 %.1f ms, p95 %.1f ms, p99 %.1f ms, max %.1f ms (%zu commands: sensor "
      "source time -> controller receipt)\n",
      s.p50_ms, s.p95_ms, s.p99_ms, s.max_ms, r.latency_ms.size());
  o += absl::StrFormat("restarts         %s\n",
                       r.restarts.empty() ? "none" : absl::StrJoin(r.restarts, ", "));
  o += absl::StrFormat("samples          %zu telemetry samples\n", r.samples.size());
  o += "plot             " + png_path + "\n";
  return o;
}

std::string ReportJson(const RunRecord& r, const Summary& s, const std::string& png_path) {
  std::string cycles, stops, restarts;
  for (double c : r.cycle_times_s) cycles += (cycles.empty() ? "" : ",") + JsonNum(c);
  for (const Stop& st : r.stops) {
    stops +=
        absl::StrFormat("%s{\"t_s\":%s,\"duration_s\":%s,\"reason\":%s}", stops.empty() ? "" : ",",
                        JsonNum(st.t_s), JsonNum(st.duration_s), JsonStr(st.reason));
  }
  for (const std::string& x : r.restarts) restarts += (restarts.empty() ? "" : ",") + JsonStr(x);
  return absl::StrFormat(
      "{\"scenario\":%s,\"duration_s\":%s,\"interrupted\":%s,\"lut\":%s,\"lut_cached\":%s,"
      "\"lut_seconds\":%s,\"missions_submitted\":%d,\"missions_done\":%d,\"mission_state\":%s,"
      "\"mission_reason\":%s,\"tasks_total\":%d,\"tasks_done\":%d,\"cycle_times_s\":[%s],"
      "\"min_separation_m\":%s,\"reduced_speed_s\":%s,\"stopped_s\":%s,\"stops\":[%s],"
      "\"latency_ms\":{\"count\":%zu,\"p50\":%s,\"p95\":%s,\"p99\":%s,\"max\":%s},"
      "\"restarts\":[%s],\"samples\":%zu,\"plot\":%s}",
      JsonStr(r.scenario), JsonNum(r.duration_s), r.interrupted ? "true" : "false", JsonStr(r.lut),
      r.lut_cached ? "true" : "false", JsonNum(r.lut_seconds), r.missions_submitted,
      r.missions_done, JsonStr(r.mission_state), JsonStr(r.mission_reason), r.tasks_total,
      r.tasks_done, cycles, JsonNum(s.min_separation_m), JsonNum(s.reduced_speed_s),
      JsonNum(s.stopped_s), stops, r.latency_ms.size(), JsonNum(s.p50_ms), JsonNum(s.p95_ms),
      JsonNum(s.p99_ms), JsonNum(s.max_ms), restarts, r.samples.size(), JsonStr(png_path));
}

absl::Status WritePlot(const RunRecord& r, const std::string& path) {
  constexpr int kW = 1200, kPanelH = 220, kLeft = 90, kRight = 30, kTop = 70, kGap = 40;
  const int h = kTop + 3 * kPanelH + 2 * kGap + 50;
  cv::Mat img(h, kW, CV_8UC3, cv::Scalar(255, 255, 255));
  const double t_end = std::max(1.0, r.samples.empty() ? 1.0 : r.samples.back().t_s);
  double sep_max = 0.5;
  for (const Sample& s : r.samples) {
    if (std::isfinite(s.separation_m)) sep_max = std::max(sep_max, s.separation_m);
  }
  sep_max = std::ceil(sep_max * 2) / 2;
  const int pw = kW - kLeft - kRight;
  auto x_of = [&](double t) { return kLeft + static_cast<int>(t / t_end * pw); };
  cv::putText(img, "ilot up: " + r.scenario, {kLeft, 30}, cv::FONT_HERSHEY_SIMPLEX, 0.7,
              cv::Scalar(0, 0, 0), 2);
  struct Panel {
    std::string title;
    double max;
    cv::Scalar colour;
    double (*value)(const Sample&);
  };
  const Panel panels[3] = {
      {"separation to nearest person [m]", sep_max, cv::Scalar(180, 90, 20),
       [](const Sample& s) { return s.separation_m; }},
      {"speed override", 1.0, cv::Scalar(30, 140, 30), [](const Sample& s) { return s.override_; }},
      {"risk K (max over control points)", 1.0, cv::Scalar(20, 20, 200),
       [](const Sample& s) { return s.risk_k; }}};
  for (int i = 0; i < 3; ++i) {
    const Panel& p = panels[i];
    const int y0 = kTop + i * (kPanelH + kGap);
    auto y_of = [&](double v) {
      return y0 + kPanelH - static_cast<int>(std::clamp(v / p.max, 0.0, 1.0) * kPanelH);
    };
    for (const Stop& st : r.stops) {  // stops shaded
      cv::rectangle(img, {x_of(st.t_s), y0},
                    {std::max(x_of(st.t_s) + 1, x_of(st.t_s + st.duration_s)), y0 + kPanelH},
                    cv::Scalar(205, 205, 255), cv::FILLED);
    }
    cv::rectangle(img, {kLeft, y0}, {kLeft + pw, y0 + kPanelH}, cv::Scalar(0, 0, 0), 1);
    for (int k = 0; k <= 4; ++k) {
      const double v = p.max * k / 4;
      const int y = y_of(v);
      cv::line(img, {kLeft - 4, y}, {kLeft + pw, y}, cv::Scalar(225, 225, 225), 1);
      cv::putText(img, absl::StrFormat("%.2f", v), {8, y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  cv::Scalar(0, 0, 0), 1);
    }
    cv::putText(img, p.title, {kLeft + 6, y0 - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.55,
                cv::Scalar(0, 0, 0), 1);
    bool have = false;
    cv::Point last;
    for (const Sample& s : r.samples) {
      const double v = p.value(s);
      if (!std::isfinite(v)) {
        have = false;
        continue;
      }
      const cv::Point pt(x_of(s.t_s), y_of(v));
      if (have) cv::line(img, last, pt, p.colour, 2, cv::LINE_AA);
      last = pt;
      have = true;
    }
  }
  const int yb = kTop + 3 * kPanelH + 2 * kGap;
  for (int k = 0; k <= 10; ++k) {
    const double t = t_end * k / 10;
    cv::putText(img, absl::StrFormat("%.0f", t), {x_of(t) - 8, yb + 20}, cv::FONT_HERSHEY_SIMPLEX,
                0.45, cv::Scalar(0, 0, 0), 1);
  }
  cv::putText(img, "time since mission submitted [s]; red: protective stop", {kLeft, yb + 42},
              cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1);
  try {
    if (!cv::imwrite(path, img)) return absl::InternalError("cannot write the plot " + path);
  } catch (const cv::Exception& e) {
    return absl::InternalError("cannot write the plot " + path + ": " + e.what());
  }
  return absl::OkStatus();
}

}  // namespace ilot::launcher
