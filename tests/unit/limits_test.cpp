// Limits on what a user asks for (<delaylab/limits.hpp>, sizes.hpp) and the
// checks of declared values: every integer parameter a shipped plugin
// declares has a range its consumer can hold, a number is finite unless its
// declaration's default is an infinity, and sizes are counted in checked
// arithmetic.
#include "test_support.hpp"

#include "sizes.hpp"

#include <delaylab/limits.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

using namespace delaylab;

TEST_CASE("every integer parameter of every shipped plugin declares both bounds within an int") {
  std::size_t integers = 0;
  for (const auto& e : test::registry().entries())
    for (const auto& d : e->params) {
      if (d.type != ParamType::integer) continue;
      INFO(e->name << "." << d.name);
      ++integers;
      REQUIRE(d.min.has_value());
      REQUIRE(d.max.has_value());
      // plugins keep them in an int or a long: the bounds must fit the smaller
      CHECK(*d.min >= std::numeric_limits<int>::min());
      CHECK(*d.max <= std::numeric_limits<int>::max());
    }
  CHECK(integers >= 6);  // arx delay, the disturbances' at and ramp's duration
}

TEST_CASE("the design model's delay and order are bounded whatever the plant reports") {
  const std::string plant = test::first_order_plant;
  auto refused = [](const std::string& toml, const std::vector<std::string>& sets) {
    try {
      test::resolve(toml, sets);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string text = "[experiment]\nsamples = 50\n" + plant +
                           "\n[predictor]\nplugin = \"smith\"\n\n[controller]\nplugin = \"pid\"\nkp = -1.0\n";
  CHECK_THAT(refused(text, {"plant.delay=301"}), Catch::Contains("plant.delay: 301 is out of range"));
  CHECK(refused(text, {"plant.delay=300"}).empty());
  CHECK_THAT(refused(text, {"model.delay=301"}), Catch::Contains("model.delay: 301 is out of range"));
  std::string a = "[";
  for (int i = 0; i < 101; ++i) a += (i ? ", " : "") + std::string("0.001");
  a += "]";
  CHECK_THAT(refused(text, {"plant.a=" + a}), Catch::Contains("plant.a: A(q⁻¹) has 101 coefficients"));
  CHECK_THAT(refused(text, {"model.a=" + a}), Catch::Contains("model.a: an order of 101"));
  CHECK_THAT(refused(text, {"experiment.samples=10000001"}), Catch::Contains("experiment.samples: 10000001 is out of range"));
}

TEST_CASE("a number is finite unless its declaration's default is that infinity") {
  const ParamDecl kp = ParamDecl::number("kp");
  CHECK_THAT(kp.check(std::numeric_limits<double>::infinity()), Catch::Contains("inf is not finite"));
  CHECK_THAT(kp.check(-std::numeric_limits<double>::infinity()), Catch::Contains("-inf is not finite"));
  CHECK_FALSE(kp.check(std::nan("")).empty());
  CHECK(kp.check(1e308).empty());
  const ParamDecl variance = ParamDecl::number("v", 0.0).at_least(0.0);
  CHECK_THAT(variance.check(std::numeric_limits<double>::infinity()), Catch::Contains("not finite"));
  CHECK(variance.valid_description() == "a finite number ≥ 0.0");
  const double inf = std::numeric_limits<double>::infinity();
  const ParamDecl u_max = ParamDecl::number("u_max", inf);
  CHECK(u_max.check(inf).empty());  // no limit, as the default says
  CHECK_FALSE(u_max.check(-inf).empty());
  CHECK(u_max.valid_description() == "a finite number or inf");
  const ParamDecl list = ParamDecl::number_list("a", std::vector<double>{});
  CHECK_THAT(list.check(std::vector<double>{1.0, inf}), Catch::Contains("has an element that is not finite"));
  CHECK_THAT(list.check(std::vector<double>{std::nan("")}), Catch::Contains("not finite"));
}

TEST_CASE("sizes are counted in checked arithmetic") {
  const std::uint64_t big = std::numeric_limits<std::uint64_t>::max();
  CHECK(checked_mul(3, 4) == std::optional<std::uint64_t>(12));
  CHECK_FALSE(checked_mul(big / 2 + 1, 2).has_value());
  CHECK_FALSE(checked_mul(std::nullopt, 1).has_value());
  CHECK(checked_add(big - 1, 1) == std::optional<std::uint64_t>(big));
  CHECK_FALSE(checked_add(big, 1).has_value());
  CHECK(format_bytes(999) == "999 bytes");
  CHECK(format_bytes(5'500'000'000) == "5.5 GB");
  CHECK(format_bytes(std::nullopt) == "more than 2^64 bytes");
  CHECK(physical_memory_bytes() > 0);
}
