// The batch runner as a user calls it: JSON on stdout, CSV files, exit codes 0, 2 and 3.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "test_util.h"

namespace mass_spring_sim {
namespace {

struct Result {
  int code = -1;
  std::string out;  // stdout and stderr together
};

Result run(const std::string& args) {
  Result r;
  const std::string cmd = std::string(MSS_RUNNER) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "mss_" + name;
}

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = temp_path(name);
  std::ofstream(path) << text;
  return path;
}

double json_value(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return -12345.0;
  return std::stod(json.substr(at + key.size() + 4));
}

TEST(Runner, DefaultSceneReportsJson) {
  const Result r = run(test::source_path("config/cloth.yaml") + " --duration 0.1 --quiet");
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* key : {"nodes", "springs", "steps", "time_step", "critical_time_step",
                          "simulated_seconds", "wall_seconds", "kinetic_energy",
                          "potential_energy", "max_strain", "instability_events"}) {
    EXPECT_NE(r.out.find(std::string("\"") + key + "\": "), std::string::npos) << key;
  }
  EXPECT_EQ(json_value(r.out, "nodes"), 400);
  EXPECT_EQ(json_value(r.out, "springs"), 1482);
  EXPECT_EQ(json_value(r.out, "instability_events"), 0);
  const double dt = json_value(r.out, "time_step");
  EXPECT_NEAR(dt, 0.9 * json_value(r.out, "critical_time_step"), 1e-12);
  EXPECT_EQ(json_value(r.out, "steps"), std::ceil(0.1 / dt - 1e-9));
  EXPECT_GE(json_value(r.out, "simulated_seconds"), 0.1 - 1e-12);
}

TEST(Runner, ContactLoadPerObstacleInTheJson) {
  // A 1 kg rope lying on a floor with friction, held by nothing: the floor carries its weight;
  // the scene without obstacles has no "contact" key.
  const std::string scene = write_file("floor.yaml",
      "environment_damping: 2\n"
      "obstacles: [{name: floor, type: plane, point: [0, 0, 0], friction: 0.5}]\n"
      "bodies: [{name: r, type: rope, nodes: 5, start: [0, 0, 0], end: [0.4, 0, 0], mass: 1,\n"
      "          stiffness: 100}]\n");
  const Result r = run(scene + " --duration 0.5 --quiet");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto at = r.out.find("\"contact\": [{\"obstacle\": \"floor\", \"body\": \"r\", "
                             "\"nodes\": 5, \"force\": [");
  ASSERT_NE(at, std::string::npos) << r.out;
  std::istringstream force(r.out.substr(r.out.find('[', r.out.find("\"force\"", at)) + 1));
  double fx = 0, fy = 0, fz = 0;
  char comma = 0;
  force >> fx >> comma >> fy >> comma >> fz;
  EXPECT_NEAR(fx, 0.0, 1e-9);
  EXPECT_NEAR(fy, 0.0, 1e-9);
  EXPECT_NEAR(fz, -9.81, 1e-9);
  const Result plain = run(test::source_path("config/cloth.yaml") + " --duration 0.01 --quiet");
  EXPECT_EQ(plain.out.find("contact"), std::string::npos) << plain.out;
}

TEST(Runner, TrajectoryAndFinalCsv) {
  const std::string scene = write_file("rope.yaml",
      "bodies: [{name: r, type: rope, nodes: 3, node_mass: 0.1, stiffness: 100, pinned: [0]}]\n");
  const std::string traj = temp_path("traj.csv"), fin = temp_path("final.csv");
  const Result r = run(scene + " --duration 0.01 --time-step 0.001 --every 5 --trajectory " + traj +
                       " --final " + fin);
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream t(traj);
  std::string line;
  std::getline(t, line);
  EXPECT_EQ(line, "time,body,node,x,y,z,vx,vy,vz");
  int rows = 0;
  while (std::getline(t, line)) ++rows;
  EXPECT_EQ(rows, 3 * (1 + 10 / 5));  // the initial state, then every 5th of 10 steps
  std::ifstream f(fin);
  std::getline(f, line);
  EXPECT_EQ(line, "time,body,node,x,y,z,vx,vy,vz");
  std::getline(f, line);
  EXPECT_EQ(line.rfind("0.01", 0), 0u) << line;
  EXPECT_NE(line.find(",r,0,"), std::string::npos);
  rows = 1;
  while (std::getline(f, line)) ++rows;
  EXPECT_EQ(rows, 3);
}

TEST(Runner, BadArgumentsExitWithCode2) {
  const std::string cloth = test::source_path("config/cloth.yaml");
  struct Case {
    std::string args, message;
  };
  for (const Case& c : std::vector<Case>{
           {"", "no scene file given"},
           {cloth + " --duration -1", "--duration: expected seconds >= 0, got '-1'"},
           {cloth + " --time-step 0", "--time-step: expected seconds > 0 or 'auto', got '0'"},
           {cloth + " --integrator leapfrog", "unknown integrator 'leapfrog'"},
           {cloth + " --every 0", "--every: expected an integer >= 1"},
           {cloth + " --bogus", "unknown option '--bogus'"},
           {cloth + " --scene-dir ''", "--scene-dir: expected a directory, got ''"},
           {"missing.yaml", "missing.yaml: cannot open scene file"},
       }) {
    const Result r = run(c.args);
    EXPECT_EQ(r.code, 2) << c.args;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << " -> " << r.out;
  }
  const std::string bad = write_file("bad.yaml",
      "bodies:\n  - {name: r, type: rope, nodes: 3, node_mass: 0.1, stiffness: -100}\n");
  const Result r = run(bad);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("mss_bad.yaml:2: bodies[0].stiffness: must be >= 0 N/m, got -100"),
            std::string::npos)
      << r.out;
}

// --scene-dir: a scene written elsewhere (as mass_spring_sweep writes each run's) finds its mesh
// files in the directory given, and only there.
TEST(Runner, SceneDirHoldsTheMeshFiles) {
  const std::string scene = write_file("elsewhere.yaml",
      "bodies:\n  - {name: m, type: mesh, file: meshes/icosphere.obj, node_mass: 0.01,\n"
      "     stiffness: 100}\n");
  const Result there = run(scene + " --duration 0.01 --quiet --scene-dir " +
                           test::source_path("config"));
  ASSERT_EQ(there.code, 0) << there.out;
  std::ifstream obj(test::source_path("config/meshes/icosphere.obj"));
  int vertices = 0;
  for (std::string line; std::getline(obj, line);) vertices += line.rfind("v ", 0) == 0;
  EXPECT_GT(vertices, 0);
  EXPECT_EQ(json_value(there.out, "nodes"), vertices);
  const Result beside = run(scene + " --duration 0.01 --quiet");
  EXPECT_EQ(beside.code, 2);
  EXPECT_NE(beside.out.find("meshes/icosphere.obj"), std::string::npos) << beside.out;
  EXPECT_EQ(run(scene + " --scene-dir").code, 2);
}

TEST(Runner, BlowUpExitsWithCode3AfterTheJson) {
  const std::string cloth = test::source_path("config/cloth.yaml");
  const Result r = run(cloth + " --duration 2 --time-step 0.002 --quiet");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("warning: time step 0.002 s is above the estimated critical"),
            std::string::npos);
  EXPECT_EQ(json_value(r.out, "instability_events"), 1);
  EXPECT_NE(r.out.find("numerical blow-up"), std::string::npos);
  EXPECT_EQ(r.out.find("nan"), std::string::npos);
}

}  // namespace
}  // namespace mass_spring_sim
