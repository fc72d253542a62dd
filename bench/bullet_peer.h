// The peer: the same cloth as bench_scenes.h (nodes, masses, springs, stiffness, damping, pins,
// gravity, time step) in Bullet 3.24 (Debian libbullet-dev, btScalar = float). Bullet's headers
// stay inside bullet_peer.cpp.
#pragma once

#include <memory>
#include <string>

#include "bench_scenes.h"

namespace mass_spring_sim {
namespace bench {

enum class BulletMode {
  // btDeformableMultiBodyDynamicsWorld + btDeformableMassSpringForce, explicit
  kDeformableExplicit,
  kDeformableImplicit,  // the same, implicit (backward Euler, Newton + CG), with projection
  kSoftBody,            // classic btSoftBody links in btSoftRigidDynamicsWorld
};

std::string bullet_mode_name(BulletMode mode);

class BulletCloth {
 public:
  BulletCloth(const ClothSpec& spec, double dt_s, BulletMode mode);
  ~BulletCloth();
  BulletCloth(const BulletCloth&) = delete;
  BulletCloth& operator=(const BulletCloth&) = delete;

  // One step of dt_s; returns the number of internal substeps Bullet took (must be 1).
  int step();
  long spring_count() const;
  // Largest |x - x_0| over the nodes [m], and whether every position is finite.
  double max_displacement_m(bool* finite) const;
  // Displacement of the middle node of the last row along z [m] (the free edge falls).
  double free_edge_dz_m() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bench
}  // namespace mass_spring_sim
