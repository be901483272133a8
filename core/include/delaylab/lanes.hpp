// Lanes: lane_width replicates of one cell run in lockstep (docs/architecture.md,
// "Lanes"). Optional for a plugin: one that provides none is run as
// lane_width instances of itself, one after the other, with the same numbers.
//
// A grid runs lane_width replicates of a cell side by side, sample by sample,
// the same loop as one replicate (engine.hpp), each plugin call serving every
// lane: one call instead of lane_width, and lane_width independent chains of
// arithmetic that the processor runs in one vector instruction each.
//
// The rule: lane k of a lane object computes exactly what a scalar instance
// built with the same parameters and restarted with streams[k] computes: the
// same operations on the same values in the same order, so that every
// replicate's numbers are bit for bit those of a run of its own. IEEE
// arithmetic rounds each element of a vector operation as it rounds the
// scalar operation, so writing the scalar code on a lane type (LaneDouble
// below) keeps the rule; a fused multiply-add, or sums taken in another order,
// would break it. The tests compare every shipped plugin's lanes with its
// scalar runs, and `delaylab run --lanes off` turns lanes off.
//
// Values cross as arrays of lane_width doubles, v[k] lane k's; a block of
// them (ŷ, the extra signals) lane-minor: value i of lane k at v[i·lane_width + k].
// A lane object serves one grid cell; the engine restarts it for the next
// lane_width replicates of that cell. The instance whose lanes() made it
// outlives it, so a lane object may refer to that instance. It need not check its inputs: a run that
// meets a non-finite value, a divergence or an exception is run again alone,
// and the scalar instance then says what happened.
#pragma once

#include <delaylab/rng.hpp>
#include <delaylab/version.hpp>

#include <cstddef>
#include <span>

namespace delaylab {

// Replicates a lane object serves: four doubles, one AVX2 register (two SSE2 ones).
inline constexpr std::size_t lane_width = 4;
static_assert(lane_width == 4, "LaneDouble is two halves of two lanes");

class DELAYLAB_API PlantLanes {
 public:
  virtual ~PlantLanes();
  // Lane k as the prototype was built, restarted with streams[k] (PluginBase::restart).
  virtual void restart(std::span<const RandomStream, lane_width> streams) = 0;
  // y[k], y_true[k] from xi[k] (Plant::measure), then the advance by u[k] (Plant::advance).
  virtual void measure(const double* xi, double* y, double* y_true) = 0;
  virtual void advance(const double* u) = 0;
};

class DELAYLAB_API PredictorLanes {
 public:
  virtual ~PredictorLanes();
  virtual void restart(std::span<const RandomStream, lane_width> streams) = 0;
  // ŷ(t+i|t) of lane k into yhat[i·lane_width + k], i = first_horizon() … d
  // (those below left as they are), extra signal j into extra[j·lane_width + k]
  // (Predictor::update).
  virtual void update(const double* y, double* yhat, double* extra) = 0;
  virtual void advance(const double* u) = 0;
};

class DELAYLAB_API ControllerLanes {
 public:
  virtual ~ControllerLanes();
  virtual void restart(std::span<const RandomStream, lane_width> streams) = 0;
  // u[k] at sample t from y[k], the set point y*(t … t+d+1) (the same in
  // every lane) and yhat, extra laid out as PredictorLanes::update writes them.
  virtual void compute(long t, const double* y, std::span<const double> setpoint, const double* yhat,
                       const double* extra, double* u) = 0;
};

class DELAYLAB_API DisturbanceLanes {
 public:
  virtual ~DisturbanceLanes();
  virtual void restart(std::span<const RandomStream, lane_width> streams) = 0;
  // ξ of lane k at sample t0 + i into out[i·lane_width + k], for the
  // out.size() / lane_width samples from t0 (Disturbance::values: blocks in
  // order, t0 = 0 first).
  virtual void values(long t0, std::span<double> out) = 0;
};

// One double a lane, for writing a plugin's lanes as its scalar code: the
// four operations act lane by lane, and a double broadcasts to every lane.
// Two GCC/Clang vectors of two doubles, each one SSE2 register: the x86-64
// baseline every build targets has no wider ones, and a vector of four is
// there taken apart through memory. Aligned as a double, so it lives
// anywhere a double does.
struct LaneDouble {
  using Half = double __attribute__((vector_size(2 * sizeof(double)), aligned(alignof(double))));
  using HalfBits = long long __attribute__((vector_size(2 * sizeof(double)), aligned(alignof(double))));
  Half lo, hi;  // lanes 0, 1 and 2, 3

  // |x| in each lane (of a half, or of all four), as std::fabs gives it:
  // the sign bit cleared, one instruction a half and no compare
  static Half abs(Half x) noexcept {
    constexpr long long magnitude = ~(1LL << 63);
    return __builtin_bit_cast(Half, __builtin_bit_cast(HalfBits, x) & HalfBits{magnitude, magnitude});
  }

  // a where mask is all ones, b where it is all zeros, lane by lane: a
  // branch of the scalar code on a comparison (mask = x < y, of halves),
  // taken in every lane without branching. The mask is made opaque: GCC 12
  // otherwise takes masks combined with & and | apart into scalar tests.
  static Half select(HalfBits mask, Half a, Half b) noexcept {
    asm("" : "+x"(mask));
    return __builtin_bit_cast(Half, (__builtin_bit_cast(HalfBits, a) & mask) | (__builtin_bit_cast(HalfBits, b) & ~mask));
  }

  LaneDouble() : lo{}, hi{} {}
  LaneDouble(double x) : lo{x, x}, hi{x, x} {}  // NOLINT: implicit, as in the scalar code
  static LaneDouble load(const double* p) noexcept {
    LaneDouble out;
    __builtin_memcpy(&out.lo, p, sizeof out.lo);
    __builtin_memcpy(&out.hi, p + 2, sizeof out.hi);
    return out;
  }
  // Lanes 0 … 3 from four values in registers: a value assembled in
  // memory from four stores and read as two vectors waits for the stores.
  static LaneDouble of(double l0, double l1, double l2, double l3) noexcept { return {Half{l0, l1}, Half{l2, l3}}; }
  static LaneDouble halves(Half l, Half h) noexcept { return {l, h}; }
  void store(double* p) const noexcept {
    __builtin_memcpy(p, &lo, sizeof lo);
    __builtin_memcpy(p + 2, &hi, sizeof hi);
  }
  double operator[](std::size_t k) const noexcept { return k < 2 ? lo[k] : hi[k - 2]; }

  friend LaneDouble operator+(LaneDouble a, LaneDouble b) noexcept { return {a.lo + b.lo, a.hi + b.hi}; }
  friend LaneDouble operator-(LaneDouble a, LaneDouble b) noexcept { return {a.lo - b.lo, a.hi - b.hi}; }
  friend LaneDouble operator*(LaneDouble a, LaneDouble b) noexcept { return {a.lo * b.lo, a.hi * b.hi}; }
  friend LaneDouble operator/(LaneDouble a, LaneDouble b) noexcept { return {a.lo / b.lo, a.hi / b.hi}; }
  LaneDouble operator-() const noexcept { return {-lo, -hi}; }
  static LaneDouble abs(LaneDouble x) noexcept { return {abs(x.lo), abs(x.hi)}; }
  LaneDouble& operator+=(LaneDouble b) noexcept { return *this = *this + b; }
  LaneDouble& operator-=(LaneDouble b) noexcept { return *this = *this - b; }
  LaneDouble& operator*=(LaneDouble b) noexcept { return *this = *this * b; }
  LaneDouble& operator/=(LaneDouble b) noexcept { return *this = *this / b; }

 private:
  LaneDouble(Half l, Half h) : lo(l), hi(h) {}
};
static_assert(sizeof(LaneDouble) == lane_width * sizeof(double), "a LaneDouble is its lanes' doubles, no padding");

}  // namespace delaylab
