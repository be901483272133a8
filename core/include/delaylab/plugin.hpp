// The plugin API: the four interfaces, what a factory receives, the
// descriptor every plugin library exports, and the registration macro.
//
// A plugin is one shared library exporting one symbol,
// `delaylab_plugin_descriptor`, made by DELAYLAB_PLUGIN(Class). Write:
//
//   class MyPredictor final : public delaylab::Predictor {
//    public:
//     static constexpr delaylab::PluginInfo info{"my_predictor", "1.0.0", "one-line summary"};
//     static std::vector<delaylab::ParamDecl> parameters();
//     explicit MyPredictor(const delaylab::BuildContext& ctx);
//    protected:
//     void do_update(double y, std::span<double> yhat, std::span<double> extra) override;
//     void do_advance(double u) override;
//   };
//   DELAYLAB_PLUGIN(MyPredictor)
//
// The public methods of each interface are non-virtual and call the protected
// do_* half (Drake's NVI), so the host's checks apply to every plugin. The
// engine calls each method at most once per sample, in the order documented
// in the engine (docs/architecture.md, "The loop"); disturbances, which do not depend on
// the loop, a block of samples at a time. All times are integer samples.
// Overriding do_restart() (see PluginBase) lets a grid reuse an instance
// from one replicate to the next.
#pragma once

#include <delaylab/errors.hpp>
#include <delaylab/lanes.hpp>
#include <delaylab/linear.hpp>
#include <delaylab/model.hpp>
#include <delaylab/params.hpp>
#include <delaylab/rng.hpp>
#include <delaylab/signals.hpp>
#include <delaylab/version.hpp>

#include <boost/config.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

namespace delaylab {

enum class PluginKind : std::uint32_t { plant = 1, disturbance = 2, predictor = 3, controller = 4 };

std::string_view to_string(PluginKind kind) noexcept;

// What a factory receives. References are valid for the call only; copy what
// the instance needs.
struct BuildContext {
  const Params& params;
  // The design model (docs/architecture.md, "The plugin kinds"): the plant's model unless the
  // experiment declares a mismatch. Null for plants and disturbances.
  const ArxModel* model = nullptr;
  // The instance's own stream; copy it. Plants and disturbances use it.
  const RandomStream& rng;
  long samples = 0;  // horizon T of the run
};

// Common base: instances are destroyed through it, inside their library.
class DELAYLAB_API PluginBase {
 public:
  virtual ~PluginBase();  // key function in the api library
  PluginBase() = default;
  PluginBase(const PluginBase&) = delete;
  PluginBase& operator=(const PluginBase&) = delete;

  // Puts the instance back in the state it was built in, with `rng` as its
  // stream, for the next run of the same experiment (the next replicate):
  // a grid of many short runs then builds each plugin once per worker, not
  // once per run. Optional. A plugin that does not override do_restart() is
  // built afresh for every run; one that does must behave exactly as a new
  // instance built with `rng` (the tests check every plugin of ours).
  // An instance is destroyed on the thread that built it, when that thread
  // next builds one or ends, not when its grid ends: keep no output for
  // the destructor to write.
  bool restart(const RandomStream& rng) { return do_restart(rng); }

  // Whether the instance, as built, is linear and time-invariant, with its
  // realization (<delaylab/linear.hpp>) or the reason it has none. Optional:
  // the default says "no linear realization", and such a plugin is analysed
  // by Monte Carlo only. A plugin that is linear should say so, exactly: the
  // host composes the closed loop from the realizations (stability, exact
  // variances, margins), and the tests compare each realization with the
  // plugin's own run. For example, a predictor ŷ(t+i|t) = g·y(t):
  //
  //   Linearity do_linearity() const override {
  //     const int d = delay();
  //     LinearRealization r;                                 // no state
  //     r.A = Eigen::MatrixXd::Zero(0, 0);
  //     r.B = Eigen::MatrixXd::Zero(0, 2);                   // inputs y(t), u(t)
  //     r.C = Eigen::MatrixXd::Zero(d + 1, 0);
  //     r.D = Eigen::MatrixXd::Zero(d + 1, 2);
  //     r.D.col(0).setConstant(gain_);                       // ŷ(t+i|t) = g y(t)
  //     return Linearity::of(std::move(r));
  //   }
  //
  // and one that is not: `return Linearity::none("the gain adapts to y");`.
  Linearity linearity() const { return do_linearity(); }

 protected:
  // Returns true when restarted; the default, false, means "build me again".
  virtual bool do_restart(const RandomStream& rng);
  virtual Linearity do_linearity() const;
};

// The process. Per sample: measure(ξ(t)), then advance(u(t)).
//   x(t+1) = f(x(t), u(t), w(t)),  y_true(t) = h(x(t), ξ(t)),  y(t) = y_true(t) + v(t)
// ξ enters at the output without delay (convention 6), so measure() takes ξ(t).
class DELAYLAB_API Plant : public PluginBase {
 public:
  static constexpr PluginKind plugin_kind = PluginKind::plant;

  // y(t) and y_true(t), the output with and without measurement noise.
  Measurement measure(double xi) { return do_measure(xi); }
  void advance(double u) { do_advance(u); }
  // The model the plant simulates, if it is an ARX model: the default design model.
  virtual std::optional<ArxModel> model() const { return std::nullopt; }
  // lane_width copies of this instance in lockstep (<delaylab/lanes.hpp>), or
  // null: the engine then runs lane_width instances one by one. Optional.
  std::unique_ptr<PlantLanes> lanes() const { return do_lanes(); }

 protected:
  virtual Measurement do_measure(double xi) = 0;
  virtual void do_advance(double u) = 0;
  virtual std::unique_ptr<PlantLanes> do_lanes() const;
};

// An additive disturbance term of ξ(t); the engine sums all of them. A
// disturbance is exogenous: it depends on t and its own stream only, never
// on the loop, so the engine asks for it a block of samples at a time:
// values(t0, out) writes ξ_k(t0 + i) into out[i]. Blocks come in order,
// t0 = 0, then the sample after the last block, …
class DELAYLAB_API Disturbance : public PluginBase {
 public:
  static constexpr PluginKind plugin_kind = PluginKind::disturbance;
  void values(long t0, std::span<double> out) { do_values(t0, out); }
  // lane_width copies in lockstep, or null (as Plant::lanes).
  std::unique_ptr<DisturbanceLanes> lanes() const { return do_lanes(); }

 protected:
  virtual void do_values(long t0, std::span<double> out) = 0;
  virtual std::unique_ptr<DisturbanceLanes> do_lanes() const;
};

// Per sample: update(y(t)) (measurement update), then advance(u(t)) (time update).
class DELAYLAB_API Predictor : public PluginBase {
 public:
  static constexpr PluginKind plugin_kind = PluginKind::predictor;

  // `delay` is d of the design model; `extra_signals` names further outputs
  // the engine records (a disturbance estimate, say), one column each;
  // `extra_labels` says how plots write each of them ("x̂_p(t)"; default:
  // the name).
  explicit Predictor(int delay, std::vector<std::string> extra_signals = {},
                     std::vector<std::string> extra_labels = {});

  const Prediction& update(double y) {
    do_update(y, yhat_out_, extra_out_);
    return prediction_;
  }
  void advance(double u) { do_advance(u); }

  int delay() const noexcept { return static_cast<int>(yhat_.size()) - 1; }
  const std::vector<std::string>& extra_signals() const noexcept { return extra_names_; }
  const std::vector<std::string>& extra_labels() const noexcept { return extra_labels_; }
  // Smallest i for which ŷ(t+i|t) is provided; d when only ŷ(t+d|t) is.
  virtual int first_horizon() const { return 0; }
  // lane_width copies in lockstep, or null (as Plant::lanes).
  std::unique_ptr<PredictorLanes> lanes() const { return do_lanes(); }

 protected:
  virtual std::unique_ptr<PredictorLanes> do_lanes() const;
  // Write ŷ(t+i|t) into yhat[i] (i = first_horizon() … d) and the extra signals.
  virtual void do_update(double y, std::span<double> yhat, std::span<double> extra) = 0;
  virtual void do_advance(double u) = 0;

 private:
  std::vector<double> yhat_;
  std::vector<double> extra_;
  std::vector<std::string> extra_names_, extra_labels_;
  Prediction prediction_;
  std::span<double> yhat_out_, extra_out_;  // yhat_ and extra_, as handed to do_update
};

// u(t) from the set point trajectory, y(t) and the prediction.
class DELAYLAB_API Controller : public PluginBase {
 public:
  static constexpr PluginKind plugin_kind = PluginKind::controller;

  double compute(const ControlInput& in) { return do_compute(in); }
  // Smallest i of ŷ(t+i|t) this controller reads; the engine refuses a
  // predictor whose first_horizon() is larger. Default: only ŷ(t+d|t).
  virtual int needs_horizon_from(int delay) const { return delay; }
  // lane_width copies in lockstep, or null (as Plant::lanes).
  std::unique_ptr<ControllerLanes> lanes() const { return do_lanes(); }

 protected:
  virtual double do_compute(const ControlInput& in) = 0;
  virtual std::unique_ptr<ControllerLanes> do_lanes() const;
};

// Name, version and summary of a plugin class: `static constexpr PluginInfo info{...}`.
struct PluginInfo {
  const char* name;
  const char* version;
  const char* summary;
};

// The one exported structure. The handshake fields come first and keep their
// layout across ABI versions; the loader reads nothing else until they match.
struct PluginDescriptor {
  std::uint32_t magic;            // descriptor_magic
  std::uint32_t abi_version;      // plugin_abi_version the plugin was built with
  const char* build_fingerprint;  // DELAYLAB_BUILD_FINGERPRINT of the plugin's build
  std::uint32_t descriptor_size;  // sizeof(PluginDescriptor) in the plugin's build
  // --- valid only when the handshake matches ---
  PluginKind kind;
  PluginInfo info;
  std::vector<ParamDecl> (*parameters)();
  PluginBase* (*create)(const BuildContext&);  // new instance; throws on bad parameters
};

inline constexpr std::uint32_t descriptor_magic = 0x424c4444u;  // "DDLB"
inline constexpr const char* descriptor_symbol = "delaylab_plugin_descriptor";

namespace detail {
template <class T>
inline constexpr int interface_count = int(std::is_base_of_v<Plant, T>) + int(std::is_base_of_v<Disturbance, T>) +
                                       int(std::is_base_of_v<Predictor, T>) + int(std::is_base_of_v<Controller, T>);

template <class T>
PluginDescriptor make_descriptor() {
  static_assert(interface_count<T> == 1,
                "DELAYLAB_PLUGIN: the class must derive from exactly one of delaylab::Plant, "
                "delaylab::Disturbance, delaylab::Predictor, delaylab::Controller");
  static_assert(std::is_constructible_v<T, const BuildContext&>,
                "DELAYLAB_PLUGIN: the class needs a constructor taking (const delaylab::BuildContext&)");
  static_assert(std::is_same_v<decltype(T::info), const PluginInfo>,
                "DELAYLAB_PLUGIN: the class needs `static constexpr delaylab::PluginInfo info{name, version, summary}`");
  static_assert(std::is_same_v<decltype(&T::parameters), std::vector<ParamDecl> (*)()>,
                "DELAYLAB_PLUGIN: the class needs `static std::vector<delaylab::ParamDecl> parameters()`");
  return PluginDescriptor{descriptor_magic,
                          plugin_abi_version,
                          DELAYLAB_BUILD_FINGERPRINT,
                          sizeof(PluginDescriptor),
                          T::plugin_kind,
                          T::info,
                          &T::parameters,
                          [](const BuildContext& ctx) -> PluginBase* { return new T(ctx); }};
}
}  // namespace detail

}  // namespace delaylab

// Exports the plugin's one symbol. Use once per library, at namespace scope.
#define DELAYLAB_PLUGIN(Class)                                                                       \
  extern "C" BOOST_SYMBOL_EXPORT const ::delaylab::PluginDescriptor* delaylab_plugin_descriptor() { \
    static const ::delaylab::PluginDescriptor descriptor = ::delaylab::detail::make_descriptor<Class>(); \
    return &descriptor;                                                                              \
  }
