// The augmented state space (Eqs. 6-7, 28) against hand-derived matrices for
// the paper's two plants, and the structured propagation against Φx + Λu + Γw.
#include <delaylab/errors.hpp>
#include <delaylab/model.hpp>

#include "paper_models.hpp"

#include <catch2/catch.hpp>

using namespace delaylab;

namespace {
const ArxModel first = test::first_order();
const ArxModel second = test::second_order();
}  // namespace

TEST_CASE("first-order plant: Eqs. 6-7 by hand") {
  const StateSpace ss = augmented_state_space(first);
  // x = [x1, x2, x3, x4]: x1 = y(t+3), x2..x4 its delayed copies, y = x4
  Eigen::MatrixXd phi(4, 4);
  phi << 0.9321, 0, 0, 0,  //
      1, 0, 0, 0,          //
      0, 1, 0, 0,          //
      0, 0, 1, 0;
  Eigen::VectorXd lambda(4), gamma(4);
  lambda << -0.1717, 0, 0, 0;
  gamma << 1, 0, 0, 0;
  Eigen::RowVectorXd theta(4);
  theta << 0, 0, 0, 1;
  CHECK(ss.phi == phi);
  CHECK(ss.lambda == lambda);
  CHECK(ss.gamma == gamma);
  CHECK(ss.theta == theta);
  CHECK(ss.n == 1);
  CHECK(ss.d == 3);
  CHECK(ss.prediction_index(3) == 0);  // ŷ(t+d|t) = x̂_n = x̂_1
  CHECK(ss.prediction_index(0) == 3);
}

TEST_CASE("second-order plant: Eqs. 6-7 by hand") {
  const StateSpace ss = augmented_state_space(second);
  // Φ1 = [0 −a2; 1 −a1], Λ1 = [b2; b1]; x3 = x2(t−1) …, y = x5
  Eigen::MatrixXd phi = Eigen::MatrixXd::Zero(5, 5);
  phi(0, 1) = -0.8981;
  phi(1, 0) = 1;
  phi(1, 1) = 1.8954;
  phi(2, 1) = 1;
  phi(3, 2) = 1;
  phi(4, 3) = 1;
  Eigen::VectorXd lambda(5), gamma(5);
  lambda << -0.7758, 0.7975, 0, 0, 0;
  gamma << 1, 1, 0, 0, 0;
  Eigen::RowVectorXd theta = Eigen::RowVectorXd::Zero(5);
  theta(4) = 1;
  CHECK(ss.phi == phi);
  CHECK(ss.lambda == lambda);
  CHECK(ss.gamma == gamma);
  CHECK(ss.theta == theta);
  CHECK(ss.prediction_index(3) == 1);  // x_n = x_2
}

TEST_CASE("Eq. 28: disturbance-augmented form, x_p first") {
  const StateSpace ss = disturbance_augmented_state_space(second);
  REQUIRE(ss.size() == 6);
  CHECK(ss.offset == 1);
  Eigen::MatrixXd phi = Eigen::MatrixXd::Zero(6, 6);
  phi(0, 0) = 1;                 // integrator
  phi(1, 0) = phi(2, 0) = 1;     // Γ1 x_p into x1, x2
  phi(1, 2) = -0.8981;
  phi(2, 1) = 1;
  phi(2, 2) = 1.8954;
  phi(3, 2) = 1;
  phi(4, 3) = 1;
  phi(5, 4) = 1;
  CHECK(ss.phi == phi);
  Eigen::VectorXd gamma = Eigen::VectorXd::Zero(6);
  gamma(0) = 1;
  CHECK(ss.gamma == gamma);
  CHECK(ss.lambda(1) == -0.7758);
  CHECK(ss.lambda(2) == 0.7975);
  CHECK(ss.theta(5) == 1);
  CHECK(ss.prediction_index(3) == 2);
}

TEST_CASE("the state space reproduces G_m = q^-(1+d) B'/A") {
  // impulse response of Θ(qI − Φ)⁻¹Λ vs the difference equation
  const StateSpace ss = augmented_state_space(second);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(ss.size());
  std::vector<double> y_ss, y_de(40, 0.0), u(40, 0.0);
  u[0] = 1.0;
  for (int t = 0; t < 40; ++t) {
    y_ss.push_back(ss.theta * x);
    x = ss.phi * x + ss.lambda * u[static_cast<std::size_t>(t)];
  }
  for (int t = 0; t < 40; ++t) {
    double v = 0.0;
    if (t >= 1) v += 1.8954 * y_de[static_cast<std::size_t>(t - 1)];
    if (t >= 2) v -= 0.8981 * y_de[static_cast<std::size_t>(t - 2)];
    if (t >= 4) v += 0.7975 * u[static_cast<std::size_t>(t - 4)];
    if (t >= 5) v -= 0.7758 * u[static_cast<std::size_t>(t - 5)];
    y_de[static_cast<std::size_t>(t)] = v;
  }
  for (int t = 0; t < 40; ++t) CHECK(y_ss[static_cast<std::size_t>(t)] == Approx(y_de[static_cast<std::size_t>(t)]).margin(1e-12));
}

TEST_CASE("StateSimulation: a copy runs on its own history, and step(u) is the step without noise") {
  for (const ArxModel& m : {first, second}) {
    for (bool augmented : {false, true}) {
      INFO("n = " << m.order() << (augmented ? ", Eq. 28" : ", Eq. 7"));
      const StateSpace ss = augmented ? disturbance_augmented_state_space(m) : augmented_state_space(m);
      StateSimulation a(ss);
      for (int k = 0; k < 150; ++k) a.step(0.1 * (k % 7) - 0.3, 0.01 * (k % 5));  // past a compaction
      StateSimulation b(a), c(ss);
      c = a;
      const Eigen::VectorXd at_copy = a.state();
      REQUIRE((b.state() - at_copy).norm() == 0.0);
      REQUIRE((c.state() - at_copy).norm() == 0.0);
      for (int k = 0; k < 200; ++k) {  // a steps alone: its copies keep the state they had
        a.step(0.2, 0.0);
        REQUIRE((b.state() - at_copy).norm() == 0.0);
        REQUIRE((c.state() - at_copy).norm() == 0.0);
      }
      for (int k = 0; k < 200; ++k) {  // and a copy that steps follows the dense model
        b.step(0.3);
        c.step(0.3, 0.0);
        for (int i = 0; i <= m.delay; ++i) REQUIRE(b.outputs()[i] == c.outputs()[i]);
      }
      const StateSimulation moved(std::move(b));
      CHECK((moved.state() - c.state()).norm() == 0.0);
    }
  }
}

TEST_CASE("StateSimulation equals the dense Φx + Λu + Γw, over many compactions of its history") {
  for (const ArxModel& m : {first, second, ArxModel{{-0.5, 0.1, 0.02}, {1.0, 0.3}, 7, 1.0},
                            ArxModel{{-0.9}, {0.5}, 0, 1.0}, ArxModel{{-0.7, 0.1}, {0.2, 0.1}, 100, 1.0}}) {
    for (bool augmented : {false, true}) {
      INFO("n = " << m.order() << ", d = " << m.delay << (augmented ? ", Eq. 28" : ", Eq. 7"));
      const StateSpace ss = augmented ? disturbance_augmented_state_space(m) : augmented_state_space(m);
      StateSimulation sim(ss);
      Eigen::VectorXd dense = Eigen::VectorXd::Random(ss.size());
      sim.set_state(dense);
      REQUIRE((sim.state() - dense).norm() == 0.0);
      for (int k = 0; k < 1000; ++k) {  // the history moves back every d + 64 steps
        const double u = 0.1 * (k % 13) - 0.7, w = 0.05 * (k % 3) - 0.02;
        dense = ss.phi * dense + ss.lambda * u + ss.gamma * w;
        sim.step(u, w);
        // outputs()[i] = x_{n+d−i}: [0] is Θx
        REQUIRE(sim.outputs()[0] == Approx((ss.theta * dense)(0)).margin(1e-12));
        for (int i = 0; i <= m.delay; ++i) REQUIRE(sim.outputs()[i] == Approx(dense(ss.prediction_index(i))).margin(1e-12));
      }
      CHECK((sim.state() - dense).norm() < 1e-12 * (1.0 + dense.norm()));
      sim.reset();
      CHECK(sim.state().norm() == 0.0);
    }
  }
}

TEST_CASE("gain factor scales B' and the static gain") {
  const ArxModel m = first.with_gain_factor(0.8);
  CHECK(m.b[0] == Approx(-0.1717 * 0.8));
  CHECK(m.static_gain() == Approx(0.8 * first.static_gain()));
  CHECK(first.static_gain() == Approx(-0.1717 / (1 - 0.9321)));
}

TEST_CASE("invalid models name the parameter") {
  try {
    augmented_state_space(ArxModel{{-0.5}, {1.0, 2.0}, 3, 1.0});
    FAIL("expected ParamError");
  } catch (const ParamError& e) {
    CHECK(e.param() == "b");
  }
  CHECK_THROWS_AS(augmented_state_space(ArxModel{{}, {1.0}, 3, 1.0}), ParamError);
  CHECK_THROWS_AS(augmented_state_space(ArxModel{{-0.5}, {1.0}, -1, 1.0}), ParamError);
}
