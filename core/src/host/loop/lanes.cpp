// Runs in lanes (<delaylab/lanes.hpp>; docs/architecture.md, "Lanes"): the
// loop of engine.hpp for lane_width replicates of one cell at once, each
// plugin call serving every lane. A plugin without lanes runs as lane_width
// instances of itself (scalar_lanes.hpp). Only the clean case runs here:
// the first non-finite value, divergence or exception in any lane ends the
// lanes' run, and the caller runs each replicate with Engine::run_into, the
// definition of a run, which then reports what happened exactly as it always
// does. A lane's arithmetic is the scalar run's, so a clean lane records bit
// for bit what run_into records.
#include "engine.hpp"
#include "scalar_lanes.hpp"

#include <emmintrin.h>  // SSE2, the x86-64 baseline

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

namespace delaylab {

namespace {
constexpr long xi_block = 256;  // as engine.cpp: disturbances are asked for blocks of this many samples
constexpr std::size_t W = lane_width;

using Half = LaneDouble::Half;

// In each lane, 0 for a finite x and NaN for an infinite or NaN one.
Half nan_unless_finite(Half x) noexcept { return x - x; }

// The tests below are SSE2's own instructions: written with vector
// operators, GCC 12 took the and-ed masks apart into the two lanes and built
// them again, one scalar at a time, before the test.
__m128d reg(Half x) noexcept { return __builtin_bit_cast(__m128d, x); }

// Whether every lane of every half is a number: one compare a half, the
// halves and-ed, one test of their sign bits (movmskpd).
template <class... H>
bool all_numbers(Half zero, H... more) noexcept {
  __m128d same = _mm_cmpeq_pd(reg(zero), reg(zero));
  ((same = _mm_and_pd(same, _mm_cmpeq_pd(reg(more), reg(more)))), ...);
  return _mm_movemask_pd(same) == 3;
}

// Whether v[0 … W−1] are all finite, and whether a[…] and b[…] all are.
bool finite(const double* v) noexcept {
  const LaneDouble x = LaneDouble::load(v);
  return all_numbers(nan_unless_finite(x.lo), nan_unless_finite(x.hi));
}
bool finite(const double* a, const double* b) noexcept {
  const LaneDouble x = LaneDouble::load(a), y = LaneDouble::load(b);
  return all_numbers(nan_unless_finite(x.lo), nan_unless_finite(x.hi), nan_unless_finite(y.lo),
                     nan_unless_finite(y.hi));
}

// In each lane the larger of a and b, b where they are equal: what
// std::max(b, a) gives, for the numbers it is used on here.
Half larger(Half a, Half b) noexcept { return a > b ? a : b; }

// Each lane's largest |v| over `samples` samples (lane-minor) and `from`,
// and whether all were finite.
bool largest_magnitude(const double* v, std::size_t samples, std::array<double, W>& from) noexcept {
  LaneDouble m = LaneDouble::load(from.data()), bad(0.0);
  for (std::size_t i = 0; i < samples * W; i += W) {
    const LaneDouble x = LaneDouble::load(v + i);
    bad += LaneDouble::halves(nan_unless_finite(x.lo), nan_unless_finite(x.hi));  // 0 while every value is finite
    const LaneDouble a = LaneDouble::abs(x);
    m = LaneDouble::halves(larger(a.lo, m.lo), larger(a.hi, m.hi));
  }
  m.store(from.data());
  return all_numbers(bad.lo, bad.hi);
}

// Whether |y| or |u| of some lane passes its bound at one of `samples`
// samples (lane-minor): the largest of each against the bound, as y and u
// are finite here.
bool passes(const double* y, const double* u, std::size_t samples, const std::array<double, W>& bound) noexcept {
  LaneDouble m(0.0);
  for (std::size_t i = 0; i < samples * W; i += W) {
    const LaneDouble yi = LaneDouble::abs(LaneDouble::load(y + i)), ui = LaneDouble::abs(LaneDouble::load(u + i));
    m = LaneDouble::halves(larger(larger(yi.lo, ui.lo), m.lo), larger(larger(yi.hi, ui.hi), m.hi));
  }
  const LaneDouble b = LaneDouble::load(bound.data());
  return _mm_movemask_pd(_mm_or_pd(_mm_cmpgt_pd(reg(m.lo), reg(b.lo)), _mm_cmpgt_pd(reg(m.hi), reg(b.hi)))) != 0;
}

// Each lane's substream `slot` (engine.cpp's slots: 0 plant, 1 predictor, 2 controller, 3 + j disturbance j).
template <std::size_t... k>
std::array<RandomStream, W> lane_streams(std::span<const std::uint64_t, W> keys, std::uint64_t slot,
                                         std::index_sequence<k...>) {
  return {RandomStream(keys[k]).substream(slot)...};
}
std::array<RandomStream, W> lane_streams(std::span<const std::uint64_t, W> keys, std::uint64_t slot) {
  return lane_streams(keys, slot, std::make_index_sequence<W>());
}

// One role's lane object: the plugin's own, or lane_width instances of it
// (scalar_lanes.hpp); `prototype`, the instance that made the lane object,
// lives as long as it (it may refer to the instance) and keeps the plugin's
// library loaded.
template <class Interface>
struct Role {
  Instance<Interface> prototype;
  std::unique_ptr<LanesOf<Interface>> own;
  LanesOf<Interface>& lanes() noexcept { return *own; }

  void build(const PluginSpec& spec, const ArxModel* model, long samples, const RandomStream& stream,
             std::size_t predictions = 0, std::size_t extras = 0) {
    prototype = PluginRegistry::create<Interface>(*spec.entry, BuildContext{spec.params, model, stream, samples});
    own = prototype->lanes();
    if (!own) own = scalar_lanes<Interface>(spec, model, samples, predictions, extras);
  }
};
}  // namespace

struct LaneInstances {
  Role<Plant> plant;
  Role<Predictor> predictor;
  Role<Controller> controller;
  std::vector<std::unique_ptr<Role<Disturbance>>> disturbances;
  int delay = 0;
  std::size_t extras = 0;
};

LaneWorkspace::LaneWorkspace() = default;
LaneWorkspace::~LaneWorkspace() = default;

const Trace& LaneWorkspace::trace(std::size_t k) const {
  Trace& tr = traces_[k];
  if (traced_[k]) return tr;
  const std::size_t T = static_cast<std::size_t>(samples_);
  tr.names = names_;
  tr.columns.resize(names_.size());
  for (std::size_t c = 0; c < names_.size(); ++c) {
    std::vector<double>& to = tr.columns[c];
    to.resize(T);
    if (c == Trace::c_t) {
      for (std::size_t t = 0; t < T; ++t) to[t] = static_cast<double>(t);
    } else if (c == Trace::c_y_sp) {
      std::copy(setpoint_, setpoint_ + T, to.begin());
    } else {
      const double* from = columns_[c].data() + k;
      for (std::size_t t = 0; t < T; ++t) to[t] = from[t * W];
    }
  }
  tr.samples = samples_;
  traced_[k] = true;
  return tr;
}

bool Engine::run_lanes(std::span<const std::uint64_t, W> keys, LaneWorkspace& ws) const {
  const Experiment& e = experiment_;
  const long T = e.samples;
  const int d = e.design_model.delay;
  const std::size_t D = e.disturbances.size();
  const bool fresh = ws.engine_id != id_ || !ws.instances;
  ws.engine_id = 0;  // until this run ends well
  ws.samples_ = 0;
  ws.traced_.fill(false);
  try {
    if (fresh) {
      ws.instances = std::make_unique<LaneInstances>();
      LaneInstances& in = *ws.instances;
      in.plant.build(e.plant, nullptr, T, RandomStream(keys[0]).substream(0));
      in.predictor.build(e.predictor, &e.design_model, T, RandomStream(keys[0]).substream(1));
      in.delay = in.predictor.prototype->delay();
      in.extras = in.predictor.prototype->extra_signals().size();
      in.controller.build(e.controller, &e.design_model, T, RandomStream(keys[0]).substream(2),
                          static_cast<std::size_t>(in.delay) + 1, in.extras);
      for (std::size_t j = 0; j < D; ++j) {
        in.disturbances.push_back(std::make_unique<Role<Disturbance>>());
        in.disturbances.back()->build(e.disturbances[j], nullptr, T, RandomStream(keys[0]).substream(3 + j));
      }
      ws.names_.assign(Trace::fixed_names.begin(), Trace::fixed_names.end());
      for (const auto& name : in.predictor.prototype->extra_signals()) ws.names_.push_back(name);
      ws.columns_.resize(ws.names_.size());
      for (std::size_t c = 0; c < ws.names_.size(); ++c)
        ws.columns_[c].resize(c == Trace::c_t || c == Trace::c_y_sp ? 0 : static_cast<std::size_t>(T) * W);
      if (D == 0) std::fill(ws.columns_[Trace::c_xi].begin(), ws.columns_[Trace::c_xi].end(), 0.0);  // ξ, once
      ws.setpoint_ = setpoint_.data();
    }
    LaneInstances& in = *ws.instances;
    if (in.delay != d) return false;  // run_into names the mismatch
    in.plant.lanes().restart(lane_streams(keys, 0));
    in.predictor.lanes().restart(lane_streams(keys, 1));
    in.controller.lanes().restart(lane_streams(keys, 2));
    for (std::size_t j = 0; j < D; ++j) in.disturbances[j]->lanes().restart(lane_streams(keys, 3 + j));
    PlantLanes& plant = in.plant.lanes();
    PredictorLanes& predictor = in.predictor.lanes();
    ControllerLanes& controller = in.controller.lanes();
    const std::size_t E = in.extras, P = static_cast<std::size_t>(d) + 1;

    // the four runs' signals, lane-minor (LaneWorkspace)
    double* const y = ws.columns_[Trace::c_y].data();
    double* const y_true = ws.columns_[Trace::c_y_true].data();
    double* const u = ws.columns_[Trace::c_u].data();
    double* const xi = ws.columns_[Trace::c_xi].data();
    double* const yhat_d = ws.columns_[Trace::c_yhat].data();
    ws.extra_columns_.resize(E);
    for (std::size_t j = 0; j < E; ++j) ws.extra_columns_[j] = ws.columns_[Trace::c_fixed + j].data();
    double* const* const extra_col = ws.extra_columns_.data();
    // one sample's ŷ and extra signals of every lane (ŷ below the first
    // horizon NaN, as Predictor leaves them), and one block of one
    // disturbance's values, lane-minor
    constexpr std::size_t block = static_cast<std::size_t>(xi_block) * W;
    ws.buffers.resize(W * (P + E) + block);
    std::fill_n(ws.buffers.begin(), W * (P + E), std::numeric_limits<double>::quiet_NaN());
    double* const yhat = ws.buffers.data();
    double* const extra = yhat + W * P;
    double* const part = extra + W * E;
    const double* const setpoint = setpoint_.data();
    std::array<double, W> scale;
    scale.fill(setpoint_scale_);

    for (long t0 = 0; t0 < T; t0 += xi_block) {
      const long t1 = std::min(T, t0 + xi_block);
      const std::size_t len = static_cast<std::size_t>(t1 - t0);
      // ξ of every lane for the block, as run_into sums it
      double* const x = xi + static_cast<std::size_t>(t0) * W;
      if (D == 1) {
        in.disturbances[0]->lanes().values(t0, std::span<double>(x, len * W));
      } else if (D > 1) {
        std::fill(x, x + len * W, 0.0);
        for (std::size_t j = 0; j < D; ++j) {
          in.disturbances[j]->lanes().values(t0, std::span<double>(part, len * W));
          for (std::size_t i = 0; i < len * W; ++i) x[i] += part[i];
        }
      }
      // (no disturbance: ξ = 0, the column as a fresh workspace zeroed it,
      // and |ξ| leaves the scale, at least 1, as it is)
      if (D > 0 && !largest_magnitude(x, len, scale)) return false;
      std::array<double, W> bound;
      for (std::size_t k = 0; k < W; ++k) bound[k] = e.divergence_bound > 0.0 ? e.divergence_bound : 1e6 * scale[k];
      for (long s = t0; s < t1; ++s) {
        const std::size_t o = static_cast<std::size_t>(s) * W;  // sample s of lane 0
        plant.measure(xi + o, y + o, y_true + o);
        if (!finite(y + o, y_true + o)) return false;
        predictor.update(y + o, yhat, extra);
        const double* const compensated = yhat + static_cast<std::size_t>(d) * W;  // ŷ(t+d|t) of each lane
        LaneDouble::load(compensated).store(yhat_d + o);
        bool bad = !finite(compensated);
        for (std::size_t j = 0; j < E; ++j) {
          LaneDouble::load(extra + j * W).store(extra_col[j] + o);
          bad |= !finite(extra + j * W);
        }
        if (bad) return false;
        controller.compute(s, y + o, std::span<const double>(setpoint + s, P + 1), yhat, extra, u + o);
        if (!finite(u + o)) return false;
        predictor.advance(u + o);
        plant.advance(u + o);
      }
      // a lane that passed its divergence bound in the block: run_into tells
      // where (four lanes a comparison, the block's results or-ed together)
      if (passes(y + static_cast<std::size_t>(t0) * W, u + static_cast<std::size_t>(t0) * W, len, bound)) return false;
    }
  } catch (...) {
    return false;  // the runs again, one by one: run_into says which plugin threw and where
  }
  ws.samples_ = T;
  ws.engine_id = id_;
  return true;
}

}  // namespace delaylab
