// What a package that builds on mass_spring_sim does with its messages and services from C++,
// against a running mass_spring_node on the shipped cloth (config/cloth.yaml: one body "cloth",
// 20 x 20 nodes, corners 0 and 19 pinned), started paused (~start_paused) so that nothing moves
// but what this client asks for:
// - ~state (mass_spring_sim/State): the body, its 400 nodes, the pins, paused;
// - ~nearest_node (mass_spring_sim/NearestNode) at the pinned corner 19's published position:
//   node 19 of "cloth" at distance 0;
// - ~step (mass_spring_sim/Step) of 5 outer steps: 5 taken, the simulated time 5 outer steps
//   on, and a ~state after it with that time and 5 x substeps more steps;
// - ~pin (mass_spring_sim/Pin) of an unknown body: refused, naming it.
//
//   service_client [NODE]     NODE: the node's name, /mass_spring_node by default
//
// Prints one line per check and exits 1 naming what failed.
#include <ros/ros.h>
#include <ros/topic.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "mass_spring_sim/NearestNode.h"
#include "mass_spring_sim/Pin.h"
#include "mass_spring_sim/State.h"
#include "mass_spring_sim/Step.h"

namespace {

int checks = 0;
int failures = 0;

void check(bool ok, const std::string& what) {
  ++checks;
  if (!ok) ++failures;
  std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
  std::fflush(stdout);
}

std::string num(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", v);
  return text;
}

mass_spring_sim::StateConstPtr wait_state(const std::string& topic, ros::NodeHandle& nh) {
  return ros::topic::waitForMessage<mass_spring_sim::State>(topic, nh, ros::Duration(10.0));
}

void check_state(const mass_spring_sim::State& s) {
  const bool one_cloth = s.body_names.size() == 1 && s.body_names[0] == "cloth" &&
                         s.body_node_count.size() == 1 && s.body_node_count[0] == 400;
  check(one_cloth && s.positions.size() == 400 && s.pinned.size() == 400 && s.live_nodes == 400u,
        "~state: one body \"cloth\" of 400 nodes (got " + std::to_string(s.body_names.size()) +
            " bodies, " + std::to_string(s.positions.size()) + " positions)");
  check(s.pinned.size() == 400 && s.pinned[0] && s.pinned[19] && !s.pinned[399],
        "~state: nodes 0 and 19 pinned, 399 not");
  check(s.paused, "~state: paused");
}

void check_nearest(const std::string& node, const mass_spring_sim::State& s) {
  mass_spring_sim::NearestNode srv;
  srv.request.point = s.positions.at(19);
  const bool called = ros::service::call(node + "/nearest_node", srv);
  const auto& r = srv.response;
  check(called && r.success && r.body == "cloth" && r.node == 19 && r.distance <= 1e-12,
        "~nearest_node at node 19's position: " +
            (called ? r.body + " node " + std::to_string(r.node) + " at " + num(r.distance) +
                          " m " + r.message
                    : std::string("the call failed")));
}

void check_step(const std::string& node, ros::NodeHandle& nh, const mass_spring_sim::State& s) {
  mass_spring_sim::Step srv;
  srv.request.steps = 5;
  const bool called = ros::service::call(node + "/step", srv);
  const auto& r = srv.response;
  const double expected = s.sim_time + 5 * s.outer_step;
  check(called && r.success && r.steps_taken == 5 && std::abs(r.sim_time - expected) <= 1e-9,
        "~step 5: " + (called
                           ? std::to_string(r.steps_taken) + " taken, sim_time " + num(r.sim_time) +
                                 " s, expected " + num(expected) + " s " + r.message
                           : std::string("the call failed")));
  if (!called) return;
  // A ~state published before the step may still be on its way: wait for the one after it.
  mass_spring_sim::StateConstPtr after;
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(10.0);
  while (ros::ok() && ros::WallTime::now() < deadline) {
    after = wait_state(node + "/state", nh);
    if (after && after->sim_time == r.sim_time) break;
  }
  const long long steps = after ? after->step - s.step : -1;
  check(after && after->sim_time == r.sim_time && steps == 5LL * s.substeps,
        "~state after ~step: " + std::to_string(steps) + " steps more, expected 5 x " +
            std::to_string(s.substeps));
}

void check_refused(const std::string& node) {
  mass_spring_sim::Pin srv;
  srv.request.body = "no_such_body";
  srv.request.nodes = {0};
  srv.request.pinned = true;
  const bool called = ros::service::call(node + "/pin", srv);
  check(called && !srv.response.success &&
            srv.response.message.find("no_such_body") != std::string::npos,
        "~pin of an unknown body refused: " +
            (called ? srv.response.message : std::string("the call failed")));
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "mass_spring_sim_consumer_cpp", ros::init_options::AnonymousName);
  ros::NodeHandle nh;
  const std::string node = argc > 1 ? argv[1] : "/mass_spring_node";
  if (!ros::service::waitForService(node + "/step", ros::Duration(30.0))) {
    std::printf("FAIL no service %s/step within 30 s\n", node.c_str());
    return 1;
  }
  const mass_spring_sim::StateConstPtr state = wait_state(node + "/state", nh);
  check(state != nullptr, "a ~state message within 10 s");
  if (state) {
    check_state(*state);
    if (state->positions.size() > 19) check_nearest(node, *state);
    check_step(node, nh, *state);
  }
  check_refused(node);
  if (failures > 0) {
    std::printf("service_client: %d of %d checks failed\n", failures, checks);
    return 1;
  }
  std::printf("service_client: all %d checks passed\n", checks);
  return 0;
}
