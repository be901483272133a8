// `delaylab check-plugin FILE.so`: what the engine relies on a plugin for,
// one named verdict a check (docs/plugin-guide.md, "Checking a plugin").
//
// The plugin is resolved inside a context experiment, as `run` would resolve
// it (so its parameters are validated by the same code, and --set works as
// in `run`): the paper's first-order plant (arx, a = −0.9321, b = −0.1717,
// d = 3, c = 0.9329) and design model, a Smith predictor and the paper's PI,
// with the plugin under test in its own kind's place. Then it is driven
// directly, sample by sample, with random inputs in the order the engine
// calls it (engine.hpp), and compared with itself and with its realization.
#include "common.hpp"

#include <delaylab/linear.hpp>

#include <Eigen/Core>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <set>
#include <limits>
#include <optional>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace delaylab::cli {

namespace {

namespace fs = std::filesystem;

// The realization must reproduce the plugin's own outputs to this fraction
// of each output's largest magnitude over the run. The two compute the same
// linear map in different orders, so they differ by rounding: about 1e-16
// times the number of operations per sample and the growth of an unstable
// mode over the run (1e-12 at most for our plants over 200 samples), well
// below 1e-9; a realization with any coefficient wrong by 1e-8 or more is
// caught.
constexpr double realization_tolerance = 1e-9;

// The context: the paper's first-order plant (Eq. 33) with the paper's PI.
constexpr const char* context_plant = "plugin = \"arx\"\na = [-0.9321]\nb = [-0.1717]\ndelay = 3\ndisturbance_gain = 0.9329\n";
constexpr const char* context_model = "a = [-0.9321]\nb = [-0.1717]\ndelay = 3\ndisturbance_gain = 0.9329\n";
constexpr const char* context_predictor = "plugin = \"smith\"\n";
constexpr const char* context_controller = "plugin = \"pid\"\nkp = -1.36\nti = 14.2\n";
constexpr const char* context_words =
    "the paper's first-order plant (arx: a = [-0.9321], b = [-0.1717], d = 3, c = 0.9329) as plant and design model, "
    "smith as predictor, PI (kp = -1.36, ti = 14.2) as controller";

struct Verdict {
  std::string name, verdict, detail;  // verdict: PASS, FAIL or SKIP
};

std::string section_of(PluginKind kind) {
  switch (kind) {
    case PluginKind::plant: return "plant";
    case PluginKind::predictor: return "predictor";
    case PluginKind::controller: return "controller";
    case PluginKind::disturbance: return "disturbance[0]";
  }
  return "plant";
}

const char* filler_of(PluginKind kind) {
  switch (kind) {
    case PluginKind::plant: return "arx";
    case PluginKind::predictor: return "smith";
    case PluginKind::controller: return "pid";
    case PluginKind::disturbance: return nullptr;
  }
  return nullptr;
}

// The plugin under test, driven as the engine drives its kind: one row of
// `inputs` a sample (the kind's signal inputs, <delaylab/linear.hpp>), one
// row of the result a sample (the kind's outputs).
class Driven {
 public:
  Driven(const PluginSpec& spec, const Experiment& e, std::uint64_t seed) : spec_(spec), e_(e) {
    build(seed);
  }

  void build(std::uint64_t seed) {
    const ArxModel* model =
        (spec_.entry->kind == PluginKind::predictor || spec_.entry->kind == PluginKind::controller) ? &e_.design_model
                                                                                                      : nullptr;
    const RandomStream rng(seed);
    instance_ = guard_plugin_call(where(), [&] {
      return PluginRegistry::create<PluginBase>(*spec_.entry, BuildContext{spec_.params, model, rng, e_.samples});
    });
  }
  // False when the plugin does not restart (the engine then builds it again).
  bool restart(std::uint64_t seed) {
    const RandomStream rng(seed);
    return guard_plugin_call(where(), [&] { return instance_->restart(rng); });
  }

  std::string where() const { return std::string(to_string(spec_.entry->kind)) + " '" + spec_.entry->name + "'"; }
  int delay() const { return e_.design_model.delay; }
  int inputs() const { return static_cast<int>(linear_inputs(spec_.entry->kind, delay()).size()); }
  int outputs() const {
    return static_cast<int>(linear_outputs(spec_.entry->kind, delay(), spec_.extra_signals).size());
  }
  // Outputs no check compares: a predictor's ŷ(t+i|t) below its first_horizon().
  int first_compared() const {
    if (spec_.entry->kind != PluginKind::predictor) return 0;
    return guard_plugin_call(where(), [&] { return static_cast<Predictor&>(*instance_).first_horizon(); });
  }

  Eigen::MatrixXd run(const Eigen::MatrixXd& s) {
    const long T = s.rows();
    const int d = delay();
    Eigen::MatrixXd z = Eigen::MatrixXd::Zero(T, outputs());
    guard_plugin_call(where(), [&] {
      switch (spec_.entry->kind) {
        case PluginKind::plant: {
          auto& p = static_cast<Plant&>(*instance_);
          for (long t = 0; t < T; ++t) {
            const Measurement m = p.measure(s(t, 1));
            p.advance(s(t, 0));
            z(t, 0) = m.y;
            z(t, 1) = m.y_true;
          }
          break;
        }
        case PluginKind::predictor: {
          auto& p = static_cast<Predictor&>(*instance_);
          const int first = p.first_horizon();
          for (long t = 0; t < T; ++t) {
            const Prediction& pr = p.update(s(t, 0));
            p.advance(s(t, 1));
            for (int i = first; i <= d; ++i) z(t, i) = pr.at(i);
            for (std::size_t k = 0; k < pr.extra.size() && d + 1 + long(k) < z.cols(); ++k) z(t, d + 1 + long(k)) = pr.extra[k];
          }
          break;
        }
        case PluginKind::controller: {
          auto& c = static_cast<Controller&>(*instance_);
          // the context predictor's extra signals, at zero: a linear controller reads none (its realization
          // has no such input), but one may look at them
          std::vector<double> sp(std::size_t(d) + 2), yhat(std::size_t(d) + 1), extra(e_.predictor.extra_signals.size());
          const Prediction pr{yhat, extra};
          for (long t = 0; t < T; ++t) {
            for (int i = 0; i <= d + 1; ++i) sp[std::size_t(i)] = s(t, i);
            for (int i = 0; i <= d; ++i) yhat[std::size_t(i)] = s(t, d + 2 + i);
            z(t, 0) = c.compute(ControlInput{t, s(t, 2 * d + 3), sp, &pr});
          }
          break;
        }
        case PluginKind::disturbance: {
          // blocks of 7 samples: the engine asks for blocks of its own size, and the values must not depend on it
          auto& dist = static_cast<Disturbance&>(*instance_);
          std::vector<double> block(7);
          for (long t0 = 0; t0 < T; t0 += 7) {
            const long n = std::min<long>(7, T - t0);
            dist.values(t0, std::span<double>(block.data(), std::size_t(n)));
            for (long i = 0; i < n; ++i) z(t0 + i, 0) = block[std::size_t(i)];
          }
          break;
        }
      }
    });
    return z;
  }

  PluginBase& instance() { return *instance_; }

 private:
  const PluginSpec& spec_;
  const Experiment& e_;
  Instance<PluginBase> instance_;
};

// Signal inputs of the kind, random and unit-sized; a controller's set point
// window is one trajectory seen d + 2 samples ahead, as the engine hands it.
Eigen::MatrixXd random_inputs(PluginKind kind, int d, int columns, long T, std::uint64_t seed) {
  RandomStream rng(seed);
  Eigen::MatrixXd s(T, columns);
  if (kind == PluginKind::controller) {
    std::vector<double> r(std::size_t(T + d + 2));
    for (double& x : r) x = rng.normal();
    for (long t = 0; t < T; ++t) {
      for (int i = 0; i <= d + 1; ++i) s(t, i) = r[std::size_t(t + i)];
      for (int c = d + 2; c < columns; ++c) s(t, c) = rng.normal();
    }
    return s;
  }
  for (long t = 0; t < T; ++t)
    for (int c = 0; c < columns; ++c) s(t, c) = rng.normal();
  return s;
}

// The realization driven by the signal inputs `s` and the noises `n` (one row
// a sample; none: zero), from rest, with its jumps or without.
Eigen::MatrixXd simulate(const LinearRealization& r, const Eigen::MatrixXd& s, bool with_jumps,
                         const Eigen::MatrixXd* n = nullptr) {
  const long T = s.rows();
  const long nn = static_cast<long>(r.noises.size());
  const long ns = r.B.cols() - nn;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(r.states());
  Eigen::MatrixXd z(T, r.C.rows());
  for (long t = 0; t < T; ++t) {
    if (with_jumps)
      for (const auto& j : r.jumps)
        if (j.at == t) x += j.dx;
    Eigen::VectorXd in(ns + nn);
    in.head(ns) = s.row(t).head(ns).transpose();
    in.tail(nn) = n ? Eigen::VectorXd(n->row(t).transpose()) : Eigen::VectorXd::Zero(nn);
    z.row(t) = (r.C * x + r.D * in).transpose();
    x = r.A * x + r.B * in;
  }
  return z;
}

std::string output_name(const Driven& p, const PluginSpec& spec, int k) {
  return linear_outputs(spec.entry->kind, p.delay(), spec.extra_signals)[std::size_t(k)];
}

// The first sample and output where two runs differ in a bit, or "".
std::string first_bit_difference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Driven& p,
                                 const PluginSpec& spec, int first_col) {
  for (long t = 0; t < a.rows(); ++t)
    for (int k = first_col; k < a.cols(); ++k)
      if (std::bit_cast<std::uint64_t>(a(t, k)) != std::bit_cast<std::uint64_t>(b(t, k))) {
        std::ostringstream o;
        o.precision(17);
        o << output_name(p, spec, k) << " at sample " << t << ": " << a(t, k) << " vs " << b(t, k);
        return o.str();
      }
  return "";
}

Verdict check_parameters(const PluginEntry& entry, const PluginSpec& spec) {
  std::vector<std::string> problems;
  std::set<std::string> names;
  for (const auto& d : entry.params) {
    if (d.name.empty()) problems.push_back("a parameter has no name");
    if (!names.insert(d.name).second) problems.push_back("two parameters are named '" + d.name + "'");
    if (d.default_value)
      if (const std::string bad = d.check(*d.default_value); !bad.empty())
        problems.push_back(d.name + ": its default " + format_value(*d.default_value) + " is outside its declaration (" +
                           bad + ")");
  }
  // describe renders: the text and the JSON of `delaylab describe`
  std::size_t rendered = 0;
  try {
    rendered = describe_text(entry).size() +
               describe_json(entry).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace).size();
  } catch (const std::exception& e) {
    problems.push_back(std::string("describe does not render: ") + e.what());
  }
  if (!problems.empty()) {
    std::string all;
    for (const auto& p : problems) all += (all.empty() ? "" : "; ") + p;
    return {"parameters", "FAIL", all};
  }
  std::string used;
  for (const auto& [name, value] : spec.params.entries()) used += (used.empty() ? "" : ", ") + name + " = " + format_value(value);
  return {"parameters", "PASS",
          std::to_string(entry.params.size()) + " declared, defaults within their declarations, describe renders (" +
              std::to_string(rendered) + " bytes of text and JSON); built with " +
              (used.empty() ? "no parameters" : used)};
}

Verdict check_realization_run(Driven& plugin, const PluginSpec& spec, const Eigen::MatrixXd& s,
                              std::uint64_t seed) {
  const Linearity& lin = *spec.linearity;
  if (!lin.is_linear()) return {"realization", "SKIP", "not linear: " + lin.reason()};
  const LinearRealization& r = lin.realization();
  if (const std::string bad = check_realization(r, spec.entry->kind, plugin.delay(), spec.extra_signals); !bad.empty())
    return {"realization", "FAIL", "does not fit a " + std::string(to_string(spec.entry->kind)) + ": " + bad};
  Eigen::MatrixXd own, theirs;
  std::string how;
  // noises that reach nothing (a variance of 0) are no noise
  const long nn = static_cast<long>(r.noises.size());
  const bool noise_free = nn == 0 || (r.B.rightCols(nn).isZero(0.0) && r.D.rightCols(nn).isZero(0.0));
  if (noise_free) {
    plugin.build(seed);
    own = plugin.run(s);
    theirs = simulate(r, s, true);
    how = "driven by the same random inputs from rest";
  } else if (s.cols() > 0) {
    // The noises cannot be matched draw for draw, but a linear plugin's
    // response is the sum of its responses to the inputs and to its noises:
    // two runs of one seed, with the inputs and with zero inputs, differ by
    // the response to the inputs alone.
    plugin.build(seed);
    const Eigen::MatrixXd with_inputs = plugin.run(s);
    plugin.build(seed);
    own = with_inputs - plugin.run(Eigen::MatrixXd::Zero(s.rows(), s.cols()));
    theirs = simulate(r, s, false);
    how = "its noises (" + std::to_string(r.noises.size()) +
          ") cancelled by differencing two runs of one seed, with and without the random inputs";
  } else {
    // A disturbance's noise has no input to difference it away with: try the
    // draws the plugin most likely made, one normal of its stream per noise
    // per sample, in order. A match is a PASS; no match says nothing.
    RandomStream stream(seed);
    Eigen::MatrixXd draws(s.rows(), nn);
    for (long t = 0; t < s.rows(); ++t)
      for (long k = 0; k < nn; ++k) draws(t, k) = stream.normal();
    plugin.build(seed);
    own = plugin.run(s);
    theirs = simulate(r, s, true, &draws);
    how = "its noise driven by the plugin's own draws (one normal of its stream per noise and sample)";
    if (!((own - theirs).cwiseAbs().maxCoeff() <= realization_tolerance * std::max(1.0, theirs.cwiseAbs().maxCoeff())))
      return {"realization", "SKIP",
              "a disturbance with noise that draws its noise otherwise than one normal a sample: its draws cannot be "
              "matched; set its noise to zero with --set (variance=0) to check the rest"};
  }
  const int first = plugin.first_compared();
  double worst = 0.0;
  std::string worst_at;
  for (int k = first; k < own.cols(); ++k) {
    const double scale = std::max(theirs.col(k).cwiseAbs().maxCoeff(), 1e-300);
    const bool zero = theirs.col(k).cwiseAbs().maxCoeff() == 0.0;
    for (long t = 0; t < own.rows(); ++t) {
      const double err = std::fabs(own(t, k) - theirs(t, k)) / (zero ? 1.0 : scale);
      if (!(err <= worst) || !std::isfinite(own(t, k))) {
        worst = std::isfinite(err) ? err : std::numeric_limits<double>::infinity();
        std::ostringstream o;
        o.precision(17);
        o << output_name(plugin, spec, k) << " at sample " << t << ": the plugin gives " << own(t, k)
          << ", its realization " << theirs(t, k);
        worst_at = o.str();
      }
    }
  }
  std::ostringstream o;
  o.precision(3);
  o << std::to_string(r.states()) << " states, " << how << " over " << s.rows() << " samples: largest difference "
    << worst << " of the output's scale (tolerance " << realization_tolerance << ")";
  if (worst > realization_tolerance) return {"realization", "FAIL", o.str() + "; worst: " + worst_at};
  return {"realization", "PASS", o.str()};
}

// NaN and huge values in each signal input, in a child process, so that a
// crash or a hang is a verdict, not the end of check-plugin.
// The plugin's lanes (<delaylab/lanes.hpp>) against four instances of it:
// lane k, restarted with the stream of seed + 10 + k and driven by inputs
// of its own (a controller's set point the same in every lane, as the
// engine hands it), must give bit for bit what an instance built with that
// stream gives from the same inputs. A disturbance's lanes are asked for
// blocks of 5 samples, its instances for blocks of 7 (Driven::run): its
// values must not depend on the blocks.
Verdict check_lanes(const PluginSpec& spec, const Experiment& e, long samples, std::uint64_t seed) {
  constexpr std::size_t W = lane_width;
  const PluginKind kind = spec.entry->kind;
  Driven proto(spec, e, seed);
  std::unique_ptr<PlantLanes> plant;
  std::unique_ptr<PredictorLanes> predictor;
  std::unique_ptr<ControllerLanes> controller;
  std::unique_ptr<DisturbanceLanes> disturbance;
  guard_plugin_call(proto.where(), [&] {
    if (kind == PluginKind::plant) plant = static_cast<Plant&>(proto.instance()).lanes();
    if (kind == PluginKind::predictor) predictor = static_cast<Predictor&>(proto.instance()).lanes();
    if (kind == PluginKind::controller) controller = static_cast<Controller&>(proto.instance()).lanes();
    if (kind == PluginKind::disturbance) disturbance = static_cast<Disturbance&>(proto.instance()).lanes();
  });
  if (!plant && !predictor && !controller && !disturbance)
    return {"lanes", "SKIP", "no lanes of its own (do_lanes): a grid runs it as four instances of itself"};
  const int d = proto.delay(), first = proto.first_compared();
  const std::size_t P = static_cast<std::size_t>(d) + 1, E = spec.extra_signals.size();
  const std::size_t Ec = e.predictor.extra_signals.size();  // a controller's context predictor's
  std::array<RandomStream, W> streams{RandomStream(seed + 10), RandomStream(seed + 11), RandomStream(seed + 12),
                                      RandomStream(seed + 13)};
  std::vector<Eigen::MatrixXd> in, alone, lanes;
  for (std::size_t k = 0; k < W; ++k) {
    in.push_back(random_inputs(kind, d, proto.inputs(), samples, seed + 20 + k));
    if (kind == PluginKind::controller) in[k].leftCols(d + 2) = in[0].leftCols(d + 2);  // one set point
    Driven twin(spec, e, seed + 10 + k);
    alone.push_back(twin.run(in[k]));
    lanes.push_back(Eigen::MatrixXd::Zero(samples, proto.outputs()));
  }
  guard_plugin_call(proto.where(), [&] {
    std::array<double, W> a{}, b{}, c{};
    std::vector<double> yhat(W * P, std::numeric_limits<double>::quiet_NaN()), extra(W * std::max(E, Ec), 0.0), sp(P + 1);
    if (plant) plant->restart(streams);
    if (predictor) predictor->restart(streams);
    if (controller) controller->restart(streams);
    if (disturbance) disturbance->restart(streams);
    // a disturbance: values(t0, …) in blocks of 5 samples (its instances alone get blocks of 7)
    std::vector<double> block(5 * W);
    for (long t0 = 0; disturbance && t0 < samples; t0 += 5) {
      const long n = std::min<long>(5, samples - t0);
      disturbance->values(t0, std::span<double>(block.data(), std::size_t(n) * W));
      for (long i = 0; i < n; ++i)
        for (std::size_t k = 0; k < W; ++k) lanes[k](t0 + i, 0) = block[std::size_t(i) * W + k];
    }
    for (long t = 0; !disturbance && t < samples; ++t) {
      if (plant) {  // measure(ξ), advance(u)
        for (std::size_t k = 0; k < W; ++k) a[k] = in[k](t, 1);
        plant->measure(a.data(), b.data(), c.data());
        for (std::size_t k = 0; k < W; ++k) a[k] = in[k](t, 0), lanes[k](t, 0) = b[k], lanes[k](t, 1) = c[k];
        plant->advance(a.data());
      } else if (predictor) {  // update(y), advance(u)
        for (std::size_t k = 0; k < W; ++k) a[k] = in[k](t, 0);
        predictor->update(a.data(), yhat.data(), extra.data());
        for (std::size_t k = 0; k < W; ++k) {
          a[k] = in[k](t, 1);
          for (std::size_t i = 0; i < P; ++i) lanes[k](t, long(i)) = yhat[i * W + k];
          for (std::size_t j = 0; j < E; ++j) lanes[k](t, long(P + j)) = extra[j * W + k];
        }
        predictor->advance(a.data());
      } else {  // compute({t, y, y*(t … t+d+1), ŷ})
        for (std::size_t i = 0; i <= P; ++i) sp[i] = in[0](t, long(i));
        for (std::size_t k = 0; k < W; ++k) {
          a[k] = in[k](t, 2 * d + 3);
          for (std::size_t i = 0; i < P; ++i) yhat[i * W + k] = in[k](t, long(P + 1 + i));
        }
        controller->compute(t, a.data(), sp, yhat.data(), extra.data(), b.data());
        for (std::size_t k = 0; k < W; ++k) lanes[k](t, 0) = b[k];
      }
    }
  });
  for (std::size_t k = 0; k < W; ++k)
    if (const std::string diff = first_bit_difference(lanes[k], alone[k], proto, spec, first); !diff.empty())
      return {"lanes", "FAIL", "lane " + std::to_string(k) + " differs from an instance run alone: " + diff};
  return {"lanes", "PASS",
          "each of its four lanes gives bit for bit an instance's run alone over " + std::to_string(samples) + " samples"};
}

Verdict check_bad_inputs(Driven& plugin, const PluginSpec& spec, std::uint64_t seed) {
  const PluginKind kind = spec.entry->kind;
  const int d = plugin.delay();
  const int columns = plugin.inputs();
  if (columns == 0) return {"bad-inputs", "SKIP", "a disturbance reads no signal of the loop"};
  const std::vector<std::string> names = linear_inputs(kind, d);
  constexpr long samples = 20, at = 5;
  constexpr int timeout_seconds = 20;
  int fds[2];
  if (::pipe(fds) != 0) throw Error(std::string("check-plugin: cannot make a pipe: ") + std::strerror(errno));
  std::cout.flush();
  std::cerr.flush();
  const pid_t child = ::fork();
  if (child < 0) throw Error(std::string("check-plugin: cannot start a child process: ") + std::strerror(errno));
  if (child == 0) {
    ::close(fds[0]);
    // a crash is the plugin's, reported by its signal: a sanitizer's own
    // handler (ASan turns SIGSEGV into a report and exit 1) would hide which
    for (const int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL}) std::signal(sig, SIG_DFL);
    ::alarm(timeout_seconds);
    auto say = [&](const std::string& line) {
      const std::string text = line + "\n";
      if (::write(fds[1], text.data(), text.size()) < 0) ::_exit(3);
    };
    for (const double bad : {std::numeric_limits<double>::quiet_NaN(), 1e300}) {
      for (int c = 0; c < columns; ++c) {
        const std::string what = std::string(std::isnan(bad) ? "NaN" : "1e300") + " in " + names[std::size_t(c)];
        say("start\t" + what);
        Eigen::MatrixXd s = random_inputs(kind, d, columns, samples, seed + 1);
        s(at, c) = bad;
        std::string outcome;
        try {
          plugin.build(seed);
          const Eigen::MatrixXd z = plugin.run(s);
          outcome = z.allFinite() ? "finite outputs" : "non-finite outputs (the engine stops such a run)";
        } catch (const std::exception& e) {
          outcome = std::string("error: ") + e.what();
        }
        for (char& ch : outcome)
          if (ch == '\n' || ch == '\t') ch = ' ';
        say("done\t" + what + "\t" + outcome);
      }
    }
    ::close(fds[1]);
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string text;
  char buffer[4096];
  for (;;) {
    const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
    if (n > 0) text.append(buffer, std::size_t(n));
    else if (n == 0 || errno != EINTR) break;
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }
  std::vector<std::string> done;
  std::string last_started;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    const auto tab = line.find('\t');
    const std::string tag = line.substr(0, tab), rest = line.substr(tab + 1);
    if (tag == "start") last_started = rest;
    if (tag == "done") {
      const auto tab2 = rest.find('\t');
      done.push_back(rest.substr(0, tab2) + ": " + rest.substr(tab2 + 1));
      last_started.clear();
    }
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const std::string why = sig == SIGALRM ? "did not finish within " + std::to_string(timeout_seconds) + " s"
                                           : std::string("crashed (") + ::strsignal(sig) + ", signal " + std::to_string(sig) + ")";
    return {"bad-inputs", "FAIL", "the plugin " + why + (last_started.empty() ? "" : " on " + last_started) +
                                      " at sample " + std::to_string(at)};
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    return {"bad-inputs", "FAIL", "the child process ended with status " + std::to_string(WEXITSTATUS(status))};
  std::string all;
  for (const auto& s : done) all += (all.empty() ? "" : "; ") + s;
  return {"bad-inputs", "PASS", "no crash with NaN or 1e300 in any input at sample " + std::to_string(at) + ": " + all};
}

}  // namespace

std::string plugin_context_section(PluginKind kind) { return section_of(kind); }

ExperimentDocument plugin_context_document(const PluginEntry& tested, long samples) {
  const PluginKind kind = tested.kind;
  std::string toml = "[experiment]\nname = \"check-plugin\"\nsamples = " + std::to_string(samples) + "\n";
  const std::string own = "plugin = \"" + tested.name + "\"\n";
  const bool is_filler = filler_of(kind) != nullptr && tested.name == filler_of(kind);
  auto place = [&](PluginKind k, const char* filler) {
    // the built-in filler's own name keeps the context's parameters (pid with the paper's PI)
    if (kind != k) return std::string(filler);
    return is_filler ? std::string(filler) : own;
  };
  toml += "[plant]\n" + place(PluginKind::plant, context_plant);
  if (kind == PluginKind::plant) toml += "[model]\n" + std::string(context_model);
  toml += "[predictor]\n" + place(PluginKind::predictor, context_predictor);
  toml += "[controller]\n" + place(PluginKind::controller, context_controller);
  if (kind == PluginKind::disturbance) toml += "[[disturbance]]\n" + own;
  return ExperimentDocument::parse_string(toml, "check-plugin context");
}

int command_check_plugin(const CheckPluginOptions& opt, const CommonOptions& common) {
  std::error_code ec;
  if (!fs::is_regular_file(opt.file, ec))
    throw ConfigError("check-plugin: " + opt.file.string() + ": " +
                      (fs::exists(opt.file, ec) ? "not a regular file" : "no such file") +
                      "; give a plugin library, e.g. build/lib/delaylab/plugins/delaylab_smith.so");
  PluginRegistry reg;
  reg.load_file(opt.file);
  const PluginEntry& tested = *reg.entries().front();
  const PluginKind kind = tested.kind;

  // the context's other plugins: every plugin on the plugin path but one of the tested plugin's name (the
  // tested library itself, or a version of it being replaced), so that --set can switch them too
  const PluginRegistry available = PluginRegistry::discover(PluginRegistry::search_path(common.plugin_path));
  for (const auto& e : available.entries())
    if (e->name != tested.name) reg.load_file(e->file);
  for (PluginKind k : {PluginKind::plant, PluginKind::predictor, PluginKind::controller}) {
    if (k == kind) continue;
    const char* name = filler_of(k);
    const PluginEntry* e = reg.find_any(name);
    if (tested.name == name)
      throw PluginLoadError("check-plugin: " + opt.file.string() + ": a " + std::string(to_string(kind)) + " named '" +
                            name + "' takes the name of the context's " + std::string(to_string(k)) + " '" + name +
                            "'; rename the plugin");
    if (!e || e->kind != k)
      throw PluginLoadError(std::string("check-plugin: the context needs the built-in ") + std::string(to_string(k)) +
                            " '" + name + "', which is not on the plugin path");
  }

  // the context experiment, with the plugin in its kind's place
  const std::string section = section_of(kind);
  const bool is_filler = filler_of(kind) != nullptr && tested.name == filler_of(kind);
  ExperimentDocument doc = plugin_context_document(tested, opt.samples);
  static const std::vector<std::string> sections = {"experiment", "plant", "model", "predictor", "controller",
                                                    "disturbance", "setpoint", "metrics"};
  std::string context_changes;
  for (const auto& assignment : opt.overrides) {
    const std::string key = assignment.substr(0, assignment.find('='));
    const std::string head = key.substr(0, std::min(key.find('.'), key.find('[')));
    // "model.delay=6", "predictor={plugin = \"kfp\"}": the context's; anything else the plugin's own
    const bool qualified = std::find(sections.begin(), sections.end(), head) != sections.end() &&
                           (key.find('.') != std::string::npos || key == head || key.find('[') != std::string::npos);
    doc.set(qualified ? assignment : section + "." + assignment);
    if (qualified) context_changes += (context_changes.empty() ? "" : ", ") + assignment;
  }
  // a parameter the user does not give takes its declared example, where it
  // has one (ParamDecl::example), else its default; a required parameter
  // without either is the user's to give (the built-in fillers have the context's)
  std::string missing, examples;
  for (const auto& d : tested.params) {
    if (is_filler) continue;
    bool given = false;
    for (const auto& a : opt.overrides)
      given = given || a.rfind(d.name + "=", 0) == 0 || a.rfind(section + "." + d.name + "=", 0) == 0;
    if (given) continue;
    if (d.example) {
      doc.set(section + "." + d.name + "=" + format_value(*d.example));
      examples += (examples.empty() ? "" : ", ") + d.name + " = " + format_value(*d.example);
    } else if (d.required()) {
      missing += (missing.empty() ? "" : ", ") + d.name + " (" + d.valid_description() + ")";
    }
  }
  const std::string context = std::string(context_words) +
                              (examples.empty() ? "" : "; its declared examples: " + examples) +
                              (context_changes.empty() ? "" : "; changed by --set: " + context_changes);
  if (!missing.empty())
    throw ConfigError("check-plugin: " + std::string(to_string(kind)) + " '" + tested.name +
                      "' has required parameters without a default: " + missing + "; give each with --set NAME=VALUE");

  std::vector<Verdict> verdicts;
  std::optional<Experiment> resolved;
  try {
    resolved = doc.resolve(reg);
  } catch (const Error& err) {
    // a value of the user's is bad input; defaults that do not build are the plugin's fault
    if (!opt.overrides.empty()) throw;
    verdicts.push_back({"parameters", "FAIL", std::string("its defaults do not build: ") + err.what()});
  }
  if (resolved) {
    const Experiment& e = *resolved;
    const PluginSpec& spec = kind == PluginKind::plant       ? e.plant
                             : kind == PluginKind::predictor ? e.predictor
                             : kind == PluginKind::controller ? e.controller
                                                              : e.disturbances.front();
    verdicts.push_back(check_parameters(tested, spec));
    Driven plugin(spec, e, opt.seed);
    const Eigen::MatrixXd s = random_inputs(kind, plugin.delay(), plugin.inputs(), opt.samples, opt.seed + 1);
    const int first = plugin.first_compared();
    try {
      const Eigen::MatrixXd a = plugin.run(s);
      Driven twin(spec, e, opt.seed);
      const Eigen::MatrixXd b = twin.run(s);
      const std::string diff = first_bit_difference(a, b, plugin, spec, first);
      verdicts.push_back(diff.empty() ? Verdict{"determinism", "PASS",
                                                "two instances of one seed give bit-identical outputs over " +
                                                    std::to_string(opt.samples) + " samples"}
                                      : Verdict{"determinism", "FAIL", "two instances of one seed differ: " + diff});
      if (!plugin.restart(opt.seed)) {
        verdicts.push_back({"restart", "SKIP", "does not restart (the engine builds it afresh for every run)"});
      } else {
        const std::string again = first_bit_difference(a, plugin.run(s), plugin, spec, first);
        verdicts.push_back(again.empty() ? Verdict{"restart", "PASS", "a restarted instance repeats its first run bit for bit"}
                                         : Verdict{"restart", "FAIL", "a restarted instance differs from its first run: " + again});
      }
      verdicts.push_back(check_realization_run(plugin, spec, s, opt.seed));
      verdicts.push_back(check_lanes(spec, e, opt.samples, opt.seed));
    } catch (const Error& err) {
      verdicts.push_back({"run", "FAIL", std::string("the plugin failed on ordinary random inputs: ") + err.what()});
    }
    verdicts.push_back(check_bad_inputs(plugin, spec, opt.seed));
  }

  int failed = 0;
  for (const auto& v : verdicts) failed += v.verdict == "FAIL";
  if (opt.json) {
    nlohmann::json checks = nlohmann::json::array();
    for (const auto& v : verdicts) checks.push_back({{"check", v.name}, {"verdict", v.verdict}, {"detail", v.detail}});
    const nlohmann::json out{{"plugin", tested.name},   {"kind", std::string(to_string(kind))},
                             {"version", tested.version}, {"file", opt.file.string()},
                             {"context", context}, {"samples", opt.samples},
                             {"seed", opt.seed},         {"checks", checks},
                             {"passed", failed == 0}};
    std::cout << out.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
  } else {
    std::cout << "check-plugin: " << to_string(kind) << " '" << tested.name << "' " << tested.version << " ("
              << opt.file.string() << ")\ncontext: " << context << "; " << opt.samples << " samples, seed "
              << opt.seed << "\n";
    for (const auto& v : verdicts) std::cout << v.verdict << " " << v.name << ": " << v.detail << '\n';
    std::cout << (failed == 0 ? "all " + std::to_string(verdicts.size()) + " checks passed or were skipped"
                              : std::to_string(failed) + " of " + std::to_string(verdicts.size()) + " checks failed")
              << '\n';
  }
  return failed == 0 ? exit_ok : exit_run_failed;
}

}  // namespace delaylab::cli
