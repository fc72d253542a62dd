// mass_spring_trade: the speed-accuracy trade study (src/tools/trade_study.h). Runs the reference
// problems x integrators x time steps and writes
//   FILE.csv           one row per run: problem,integrator,time_step,dt_over_dt_cr,steps,
//                      end_time,error,cpu_per_sim_second,stable
//   FILE.problems.csv  one row per problem: its reference, the reference's stated error, the
//                      smallest error quoted, and whether it is smooth (order-checked) or chaotic
//   FILE.orders.csv    one row per problem and integrator: nominal and observed order
// `error` is problem-specific and dimensionless; cpu_per_sim_second is seconds of stepping per
// simulated second on one core. scripts/trade_study.sh turns them into work-precision diagrams
// and a summary (scripts/plot_trade.py).
//
// Exit status 1 when a problem is refused (its reference error is not kReferenceMargin below the
// smallest error quoted for it: its runs are not written), 3 when an order check fails (the
// files are complete; the summary marks the failure).
//
//   mass_spring_trade [--out FILE.csv] [--quick] [--problem NAME]
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "mass_spring_sim/core/settings.h"
#include "trade_study.h"

namespace mss = mass_spring_sim;
namespace trade = mass_spring_sim::trade;

namespace {

std::string csv_field(const std::string& s) {
  std::string out = "\"";
  for (char c : s) out += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// Keeps the problem named `only` in `list`; false (and the names on stderr) when there is none.
bool keep_only(const std::string& only, std::vector<trade::Problem>* list) {
  std::vector<trade::Problem> kept;
  for (const trade::Problem& p : *list)
    if (p.name == only) kept.push_back(p);
  if (kept.empty()) {
    std::string names;
    for (const trade::Problem& p : *list) names += (names.empty() ? "" : ", ") + p.name;
    std::cerr << "mass_spring_trade: unknown problem '" << only << "' (problems: " << names
              << ")\n";
    return false;
  }
  *list = kept;
  return true;
}

// One problem's rows: its description and reference in `pcsv`, its runs in `csv` and its order
// checks in `ocsv` (none of either when its reference was refused, counted in *refused).
void write_problem(const trade::Problem& p, const trade::ProblemResult& r, std::ofstream& csv,
                   std::ofstream& pcsv, std::ofstream& ocsv, int* refused, int* order_failures) {
  char buf[512];
  std::snprintf(buf, sizeof buf, ",%.9g,%d,%d,%d,", p.duration_s, p.smooth ? 1 : 0,
                p.chaotic ? 1 : 0, r.spring_damping ? 1 : 0);
  pcsv << p.name << "," << csv_field(p.description) << buf << csv_field(r.reference_note);
  std::snprintf(buf, sizeof buf, ",%.3g,%.3g,%d\n", r.reference_error, r.smallest_error,
                r.reference_ok ? 0 : 1);
  pcsv << buf << std::flush;
  if (!r.reference_ok) {
    ++*refused;
    std::fprintf(stderr,
                 "mass_spring_trade: problem %s refused: its reference error %.3g is not %gx "
                 "below the smallest error quoted, %.3g\n",
                 p.name.c_str(), r.reference_error, trade::kReferenceMargin, r.smallest_error);
    return;
  }
  for (const trade::Run& run : r.runs) {
    std::snprintf(buf, sizeof buf, "%s,%s,%.9g,%.6g,%lld,%.15g,%.6g,%.6g,%d\n", p.name.c_str(),
                  mss::integrator_name(run.type).c_str(), run.dt_s, run.dt_over_cd_critical,
                  run.steps, run.end_time_s, run.error, run.cpu_per_sim_s, run.stable ? 1 : 0);
    csv << buf;
  }
  csv << std::flush;
  for (const trade::OrderCheck& o : r.orders) {
    std::snprintf(buf, sizeof buf, "%s,%s,%g,%.3f,%d,%d\n", p.name.c_str(),
                  mss::integrator_name(o.type).c_str(), o.nominal, o.observed,
                  o.checked ? 1 : 0, o.ok ? 1 : 0);
    ocsv << buf;
    if (o.checked) {
      std::fprintf(stderr, "%s %-20s order %.2f (nominal %g)%s\n", p.name.c_str(),
                   mss::integrator_name(o.type).c_str(), o.observed, o.nominal,
                   o.ok ? "" : "  ** outside +-0.3 **");
    }
    if (!o.ok) ++*order_failures;
  }
  ocsv << std::flush;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path = "trade.csv", only;
  bool quick = false;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "--out" && k + 1 < argc) {
      out_path = argv[++k];
    } else if (a == "--quick") {
      quick = true;
    } else if (a == "--problem" && k + 1 < argc) {
      only = argv[++k];
    } else {
      std::cerr << "usage: mass_spring_trade [--out FILE.csv] [--quick] [--problem NAME]\n";
      return 2;
    }
  }
  std::vector<trade::Problem> list = trade::problems(quick);
  if (!only.empty() && !keep_only(only, &list)) return 2;
  const std::string stem = out_path.size() > 4 && out_path.substr(out_path.size() - 4) == ".csv"
                               ? out_path.substr(0, out_path.size() - 4)
                               : out_path;
  std::ofstream csv(out_path), pcsv(stem + ".problems.csv"), ocsv(stem + ".orders.csv");
  if (!csv || !pcsv || !ocsv) {
    std::cerr << "mass_spring_trade: cannot write '" << out_path << "' and its companions\n";
    return 2;
  }
  csv << "problem,integrator,time_step,dt_over_dt_cr,steps,end_time,error,cpu_per_sim_second,"
         "stable\n";
  pcsv << "problem,description,duration,smooth,chaotic,spring_damping,reference,"
          "reference_error,smallest_error,refused\n";
  ocsv << "problem,integrator,nominal,observed,checked,ok\n";
  int refused = 0, order_failures = 0, done = 0;
  for (const trade::Problem& p : list) {
    const trade::ProblemResult r = trade::run_problem(p, quick, [&](const std::string& line) {
      std::fprintf(stderr, "[%3d] %s\n", ++done, line.c_str());
    });
    write_problem(p, r, csv, pcsv, ocsv, &refused, &order_failures);
  }
  std::fprintf(stderr, "mass_spring_trade: wrote %s (%d problems, %d refused, %d order checks "
               "failed)\n", out_path.c_str(), static_cast<int>(list.size()), refused,
               order_failures);
  if (refused) return 1;
  return order_failures ? 3 : 0;
}
