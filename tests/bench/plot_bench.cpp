// Rendering one 3-subplot figure of 2000 samples per series (a time-response
// report: output with set point and a banded prediction, control signal as
// steps, error on a log axis), and PNG encoding of it, measured separately.
// Target: render < 100 ms.
#include "response_figure.hpp"

#include <delaylab/reports/plot.hpp>

#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

using namespace delaylab::reports;

namespace {

Figure response_figure(int n) {
  std::vector<double> t(n);
  for (int i = 0; i < n; ++i) t[i] = 0.1 * i;
  Figure fig = delaylab::test::response_layout("bench", "Step response, d = 7 samples: ŷ and y");
  Axes &y = fig.subplots[0], &u = fig.subplots[1], &e = fig.subplots[2];
  Series r{.label = "set point", .x = t, .color = Color{0, 0, 0}, .style = LineStyle::dashed, .width = 1.5};
  Series out{.label = "y", .x = t};
  Series pred{.label = "ŷ ± 2σ", .x = t};
  Series ctl{.label = "u", .x = t, .step = true};
  Series err{.label = "|e|", .x = t};
  for (int i = 0; i < n; ++i) {
    const double tt = t[i];
    const double step = tt < 20 ? 0.0 : 1.0;
    const double resp = step * (1 - std::exp(-(tt - 20) / 8.0) * std::cos((tt - 20) * 0.3));
    const double noise = 0.02 * std::sin(tt * 5.3) + 0.01 * std::cos(tt * 11.0);
    r.y.push_back(step);
    out.y.push_back(resp + noise);
    pred.y.push_back(resp);
    pred.band_lo.push_back(resp - 0.05);
    pred.band_hi.push_back(resp + 0.05);
    ctl.y.push_back(i % 10 == 0 || i == 0 ? 2 * step + noise : ctl.y.back());
    err.y.push_back(0.002 + 0.05 * std::exp(-tt / 30) * (1.1 + std::sin(tt)));
  }
  y.series = {r, out, pred};
  u.series = {ctl};
  e.series = {err};
  return fig;
}

void BM_render_3x2000(benchmark::State& state) {
  const Figure fig = response_figure(2000);
  (void)render(fig);  // fonts loaded outside the timing
  for (auto _ : state) {
    cv::Mat img = render(fig);
    benchmark::DoNotOptimize(img.data);
  }
  state.SetLabel("1200 x " + std::to_string(render(fig).rows) + " px");
}
BENCHMARK(BM_render_3x2000)->Unit(benchmark::kMillisecond);

void BM_encode_png_3x2000(benchmark::State& state) {
  const cv::Mat img = render(response_figure(2000));
  std::size_t bytes = 0;
  for (auto _ : state) {
    auto png = encode_png(img, "bench");
    bytes = png.size();
    benchmark::DoNotOptimize(png.data());
  }
  state.SetLabel(std::to_string(bytes / 1024) + " KiB");
}
BENCHMARK(BM_encode_png_3x2000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
