// The trade study checks itself (src/tools/trade_study.h): the quick problems, run through the
// same code as mass_spring_trade, must end every run at exactly T, have references at least
// kReferenceMargin below the smallest error they judge, and show each method's nominal order
// (within kOrderTolerance) over its three smallest steps on the smooth problems.
#include <gtest/gtest.h>

#include <cmath>

#include "mass_spring_sim/core/settings.h"
#include "trade_study.h"

namespace mass_spring_sim {
namespace {

TEST(TradeStudy, StepCountsHalveExactlyAndEndAtT) {
  trade::Problem p = trade::problems(true).at(0);
  p.samples = 5;
  const trade::Rung& r = trade::rung(IntegratorType::kCentralDifference);
  const std::vector<long long> full = trade::step_counts(p, r, 0.013, false);
  ASSERT_EQ(static_cast<int>(full.size()), r.levels);
  // n_0 = ceil(T / (0.9 x 0.013 s)) rounded up to a multiple of the 5 samples.
  const long long n0 = static_cast<long long>(std::ceil(p.duration_s / (0.9 * 0.013)));
  EXPECT_EQ(full[0], ((n0 + 4) / 5) * 5);
  for (std::size_t k = 1; k < full.size(); ++k) EXPECT_EQ(full[k], 2 * full[k - 1]);
  const std::vector<long long> quick = trade::step_counts(p, r, 0.013, true);
  ASSERT_EQ(static_cast<int>(quick.size()), r.levels_quick);
  EXPECT_EQ(quick.back(), full.back());
}

TEST(TradeStudy, UnknownRungIsNamed) {
  try {
    trade::rung(static_cast<IntegratorType>(999));
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("is not on the ladder"), std::string::npos) << e.what();
  }
}

TEST(TradeStudy, ObservedOrderOfExactPowerLaws) {
  std::vector<trade::Run> runs(3);
  for (int k = 0; k < 3; ++k) {
    runs[k].dt_s = 0.1 / (1 << k);
    runs[k].error = 3.0 * std::pow(runs[k].dt_s, 2.0);
  }
  EXPECT_NEAR(trade::observed_order(runs), 2.0, 1e-12);
  runs[1].stable = false;
  EXPECT_TRUE(std::isnan(trade::observed_order(runs)));
}

// The quick study: every check the full study makes, on small problems.
TEST(TradeStudy, QuickStudyChecksItself) {
  for (const trade::Problem& p : trade::problems(true)) {
    SCOPED_TRACE(p.name);
    const trade::ProblemResult r = trade::run_problem(p, true, nullptr);
    ASSERT_FALSE(r.runs.empty());
    for (const trade::Run& run : r.runs) {
      // dt = T / n: the clock (a sum of n steps) ends at T up to the rounding of the sum.
      EXPECT_NEAR(run.end_time_s, p.duration_s, 1e-12 * run.steps * p.duration_s)
          << integrator_name(run.type) << " at T/" << run.steps;
      EXPECT_DOUBLE_EQ(run.dt_s * static_cast<double>(run.steps), p.duration_s);
    }
    EXPECT_TRUE(r.reference_ok) << "reference error " << r.reference_error
                                << " against the smallest error quoted " << r.smallest_error;
    EXPECT_LE(r.reference_error * trade::kReferenceMargin, r.smallest_error);
    int checked = 0;
    for (const trade::OrderCheck& o : r.orders) {
      if (!o.checked) continue;
      ++checked;
      EXPECT_NEAR(o.observed, o.nominal, trade::kOrderTolerance) << integrator_name(o.type);
    }
    if (p.smooth) {
      EXPECT_GE(checked, 4) << "the explicit methods claim orders on every smooth problem";
    }
  }
}

}  // namespace
}  // namespace mass_spring_sim
