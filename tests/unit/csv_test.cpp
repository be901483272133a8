// csv.hpp: RFC 4180 fields and lines, the one writer of every CSV delaylab writes.
#include "csv.hpp"

#include <catch2/catch.hpp>

using namespace delaylab;

TEST_CASE("a plain field is written as it is") {
  CHECK(csv_field("var_e") == "var_e");
  CHECK(csv_field("0.25") == "0.25");
  CHECK(csv_field("") == "");
  CHECK(csv_field("α = 1; x") == "α = 1; x");
}

TEST_CASE("a comma or a quote or a line break quotes the field and its quotes are doubled") {
  CHECK(csv_field("SP, α = 1") == "\"SP, α = 1\"");
  CHECK(csv_field("[-0.9,0.01]") == "\"[-0.9,0.01]\"");
  CHECK(csv_field("KFP \"steady\"") == "\"KFP \"\"steady\"\"\"");
  CHECK(csv_field("two\nlines") == "\"two\nlines\"");
  CHECK(csv_field("cr\r") == "\"cr\r\"");
}

TEST_CASE("a line joins its fields with commas and ends in a newline") {
  CHECK(csv_line({"cell", "SP, α = 1", "0.5"}) == "cell,\"SP, α = 1\",0.5\n");
  CHECK(csv_line({}) == "\n");
}

// csv_read.hpp (delaylab diff): what the writer wrote reads back field for field.
#include "csv_read.hpp"

#include <delaylab/errors.hpp>

TEST_CASE("csv_rows reads back what csv_line writes, quotes, commas and line breaks included") {
  const std::vector<std::vector<std::string>> rows = {
      {"series", "x", "var_e_mean"}, {"SP, α = 1", "[-0.9,0.01]", "0.25"}, {"KFP \"steady\"", "two\nlines", ""}, {""}};
  std::string text;
  for (const auto& r : rows) text += csv_line(r);
  CHECK(csv_rows(text, "t.csv") == rows);
  CHECK(csv_rows("a,b\r\nc,d", "t.csv") == std::vector<std::vector<std::string>>{{"a", "b"}, {"c", "d"}});
  CHECK(csv_rows("", "t.csv").empty());
  CHECK_THROWS_AS(csv_rows("a,\"open\nb", "t.csv"), ConfigError);
  CHECK_THROWS_WITH(csv_rows("a\nb,\"open", "t.csv"), Catch::Contains("t.csv: line 2"));
}
