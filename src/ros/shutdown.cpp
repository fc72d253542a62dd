#include "shutdown.h"

#include <ros/ros.h>

#include <atomic>
#include <csignal>

namespace mass_spring_sim {
namespace ros_layer {

namespace {

// Written by the signal handler, read by the simulation thread.
std::atomic<bool> g_signal_received{false};
static_assert(std::atomic<bool>::is_always_lock_free, "a signal handler needs a lock-free flag");

extern "C" void on_signal(int /*signal*/) { g_signal_received.store(true); }

}  // namespace

void install_shutdown_handlers() {
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;  // a system call the signal interrupts carries on
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

bool shutdown_requested() { return g_signal_received.load() || !ros::ok(); }

}  // namespace ros_layer
}  // namespace mass_spring_sim
