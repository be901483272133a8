// `delaylab analyze --json`: the documented keys and the paper's claims
// (Eq. 26: KFP G_F(1) ≠ 1; Eq. 30: MKFP G_F(1) = 1; SP G_F = exponential
// filter; the multiplication counts of "Implementation of the KFP").
#include "cli_support.hpp"

#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <string>

namespace {
using delaylab::test::CliResult;
using delaylab::test::Scratch;
CliResult cli(const std::string& args) {
  const Scratch s("analyze");
  return delaylab::test::run_cli(s, args);
}
const std::string examples = std::string(DELAYLAB_SOURCE_DIR) + "/experiments/examples/";
}  // namespace

TEST_CASE("analyze --json: KFP on the first-order plant") {
  const CliResult o = cli("analyze " + examples + "kfp-pi.toml --json");
  REQUIRE(o.code == 0);
  const auto j = nlohmann::json::parse(o.out);
  for (const char* key : {"predictor", "kalman_gain", "riccati", "filter_poles", "stable", "gf", "multiplications"})
    CHECK(j.contains(key));
  CHECK(j["predictor"] == "kfp");
  CHECK(j["kalman_gain"].size() == 4);
  CHECK(j["riccati"].size() == 16);
  CHECK(j["gf"]["den"][0].get<double>() == 1.0);
  CHECK(std::abs(j["gf"]["dc_gain"].get<double>() - 1.0) > 1e-3);  // Eq. 26
  CHECK(j["stable"] == true);
  CHECK(j["multiplications_all"]["time-varying"]["dense"]["multiplications"] == 208);  // the paper's count
  CHECK(j["multiplications"]["structured"].get<long>() < j["multiplications"]["dense"].get<long>());
}

TEST_CASE("analyze --json: MKFP's G_F(1) = 1 (Eq. 30), x_p first in the gain") {
  const CliResult o = cli("analyze " + examples + "mkfp-pi.toml --json");
  REQUIRE(o.code == 0);
  const auto j = nlohmann::json::parse(o.out);
  CHECK(j["gf"]["dc_gain"].get<double>() == Approx(1.0).margin(1e-9));
  CHECK(j["kalman_gain"].size() == 5);
  CHECK(j["riccati"].size() == 25);
}

TEST_CASE("analyze: the Smith predictor's G_F is the exponential filter") {
  const CliResult o = cli("analyze " + examples + "smith-pi.toml --set predictor.alpha=0.25 --json");
  REQUIRE(o.code == 0);
  const auto j = nlohmann::json::parse(o.out);
  CHECK(j["gf"]["num"][0].get<double>() == Approx(0.25));
  CHECK(j["gf"]["den"][1].get<double>() == Approx(-0.75));
  CHECK(j["kalman_gain"].is_null());
  const CliResult text = cli("analyze " + examples + "smith-pi.toml");
  CHECK(text.code == 0);
  CHECK(text.out.find("G_F(1)") != std::string::npos);
}

TEST_CASE("analyze refuses a predictor without an innovation form") {
  const CliResult o = cli("analyze " + examples + "smith-pi.toml --set predictor.plugin=none --set predictor.alpha=1");
  CHECK(o.code == 2);
}

TEST_CASE("analyze: imc shows its designed G_F, filtered_smith its F_r and the poles it cancels") {
  const CliResult o = cli("analyze " + examples + "imc-pi.toml --where predictor=IMC --where predictor.lambda=0.4 --json");
  REQUIRE(o.code == 0);
  const auto j = nlohmann::json::parse(o.out);
  CHECK(j["predictor"] == "imc");
  // order 2, λ = 0.4: (1 − λ)² / (1 − 2λ q⁻¹ + λ² q⁻²)
  REQUIRE(j["gf"]["num"].size() == 1);
  CHECK(j["gf"]["num"][0].get<double>() == Approx(0.36).epsilon(1e-15));
  REQUIRE(j["gf"]["den"].size() == 3);
  CHECK(j["gf"]["den"][0].get<double>() == 1.0);
  CHECK(j["gf"]["den"][1].get<double>() == Approx(-0.8).epsilon(1e-15));
  CHECK(j["gf"]["den"][2].get<double>() == Approx(0.16).epsilon(1e-15));
  const CliResult text = cli("analyze " + examples + "filtered-smith-level-loop.toml --where predictor=FSP "
                             "--where predictor.lambda=0.5");
  REQUIRE(text.code == 0);
  CHECK(text.out.find("(= 1: offset-free") != std::string::npos);
  CHECK(text.out.find("vanishes at") != std::string::npos);
  CHECK(text.out.find("(stable)") != std::string::npos);
}
