#include "bullet_peer.h"

#include <btBulletDynamicsCommon.h>

#include <BulletSoftBody/btDeformableBodySolver.h>
#include <BulletSoftBody/btDeformableGravityForce.h>
#include <BulletSoftBody/btDeformableMassSpringForce.h>
#include <BulletSoftBody/btDeformableMultiBodyConstraintSolver.h>
#include <BulletSoftBody/btDeformableMultiBodyDynamicsWorld.h>
#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <BulletSoftBody/btSoftRigidDynamicsWorld.h>
#include <cmath>
#include <vector>

namespace mass_spring_sim {
namespace bench {

std::string bullet_mode_name(BulletMode mode) {
  switch (mode) {
    case BulletMode::kDeformableExplicit: return "bullet_deformable_explicit";
    case BulletMode::kDeformableImplicit: return "bullet_deformable_implicit";
    case BulletMode::kSoftBody: return "bullet_softbody";
  }
  return "bullet";
}

struct BulletCloth::Impl {
  BulletMode mode;
  btScalar dt;
  int rows, cols;
  std::unique_ptr<btSoftBodyRigidBodyCollisionConfiguration> config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  std::unique_ptr<btDeformableBodySolver> deformable_solver;
  std::unique_ptr<btConstraintSolver> constraint_solver;
  std::unique_ptr<btDiscreteDynamicsWorld> world;
  std::unique_ptr<btSoftBody> body;
  std::unique_ptr<btDeformableMassSpringForce> spring_force;
  std::unique_ptr<btDeformableGravityForce> gravity_force;
  std::vector<btVector3> x0;

  ~Impl() {
    // The world references the body and the forces: take them out first.
    if (auto* dw = dynamic_cast<btDeformableMultiBodyDynamicsWorld*>(world.get())) {
      dw->removeSoftBody(body.get());
    } else if (auto* sw = dynamic_cast<btSoftRigidDynamicsWorld*>(world.get())) {
      sw->removeSoftBody(body.get());
    }
    world.reset();
  }
};

BulletCloth::BulletCloth(const ClothSpec& spec, double dt_s, BulletMode mode)
    : impl_(new Impl) {
  Impl& m = *impl_;
  m.mode = mode;
  m.dt = static_cast<btScalar>(dt_s);
  m.rows = spec.rows;
  m.cols = spec.cols;
  const int n = spec.rows * spec.cols;
  const double dx = spec.size_m / (spec.cols - 1);
  const double dy = spec.size_m / (spec.rows - 1);
  // Same nodes as builders.cpp: node (r, c) = r * cols + c at (c dx, r dy, 1).
  m.x0.resize(n);
  for (int r = 0; r < spec.rows; ++r) {
    for (int c = 0; c < spec.cols; ++c) {
      m.x0[r * spec.cols + c] = btVector3(static_cast<btScalar>(c * dx),
                                          static_cast<btScalar>(r * dy), btScalar(1));
    }
  }
  std::vector<btScalar> mass(n, static_cast<btScalar>(spec.mass_kg / n));
  const btVector3 gravity(0, 0, static_cast<btScalar>(spec.gravity_m_per_s2));

  m.config.reset(new btSoftBodyRigidBodyCollisionConfiguration());
  m.dispatcher.reset(new btCollisionDispatcher(m.config.get()));
  m.broadphase.reset(new btDbvtBroadphase());
  btSoftBodyWorldInfo* info = nullptr;
  if (mode == BulletMode::kSoftBody) {
    m.constraint_solver.reset(new btSequentialImpulseConstraintSolver());
    auto* w = new btSoftRigidDynamicsWorld(m.dispatcher.get(), m.broadphase.get(),
                                           m.constraint_solver.get(), m.config.get());
    m.world.reset(w);
    w->setGravity(gravity);
    info = &w->getWorldInfo();
  } else {
    m.deformable_solver.reset(new btDeformableBodySolver());
    auto* cs = new btDeformableMultiBodyConstraintSolver();
    cs->setDeformableSolver(m.deformable_solver.get());
    m.constraint_solver.reset(cs);
    auto* w = new btDeformableMultiBodyDynamicsWorld(m.dispatcher.get(), m.broadphase.get(), cs,
                                                     m.config.get(), m.deformable_solver.get());
    m.world.reset(w);
    w->setGravity(gravity);
    info = &w->getWorldInfo();
    w->setImplicit(mode == BulletMode::kDeformableImplicit);
    // Without projection the implicit solve leaves the cloth in place.
    w->setUseProjection(mode == BulletMode::kDeformableImplicit);
  }
  info->m_gravity = gravity;
  info->air_density = 0;
  info->m_sparsesdf.Initialize();

  m.body.reset(new btSoftBody(info, n, m.x0.data(), mass.data()));
  btSoftBody* b = m.body.get();
  // Same springs in the same order as builders.cpp: edges, then both shear diagonals.
  auto id = [&](int r, int c) { return r * spec.cols + c; };
  for (int r = 0; r < spec.rows; ++r) {
    for (int c = 0; c < spec.cols; ++c) {
      if (c + 1 < spec.cols) b->appendLink(id(r, c), id(r, c + 1));
      if (r + 1 < spec.rows) b->appendLink(id(r, c), id(r + 1, c));
    }
  }
  for (int r = 0; r + 1 < spec.rows; ++r) {
    for (int c = 0; c + 1 < spec.cols; ++c) {
      b->appendLink(id(r, c), id(r + 1, c + 1));
      b->appendLink(id(r, c + 1), id(r + 1, c));
    }
  }
  // Pins: infinite mass (inverse mass 0), as our two pinned corners.
  b->setMass(id(0, 0), 0);
  b->setMass(id(0, spec.cols - 1), 0);
  // Nothing to collide with: no collision work, as in our step.
  b->m_cfg.collisions = 0;
  b->m_cfg.kDP = 0;  // no global velocity damping (our environment_damping is 0)
  // Otherwise the cloth goes to sleep once it is slow, and a sleeping cloth is very fast.
  b->setActivationState(DISABLE_DEACTIVATION);

  if (mode == BulletMode::kSoftBody) {
    // Classic links are position constraints with a stiffness coefficient in [0, 1] (kLST), not
    // N/m: the closest match is fully stiff links, one position iteration.
    b->m_materials[0]->m_kLST = 1;
    b->m_cfg.piterations = 1;
    static_cast<btSoftRigidDynamicsWorld*>(m.world.get())->addSoftBody(b);
  } else {
    auto* w = static_cast<btDeformableMultiBodyDynamicsWorld*>(m.world.get());
    w->addSoftBody(b);
    // k [N/m] and d [N*s/m] along the spring (momentum conserving: Eq. 2's projection).
    m.spring_force.reset(new btDeformableMassSpringForce(
        static_cast<btScalar>(spec.stiffness_n_per_m),
        static_cast<btScalar>(spec.damping_n_s_per_m), true));
    w->addForce(b, m.spring_force.get());
    m.gravity_force.reset(new btDeformableGravityForce(gravity));
    w->addForce(b, m.gravity_force.get());
  }
}

BulletCloth::~BulletCloth() = default;

int BulletCloth::step() {
  // maxSubSteps = 0: exactly one internal step of dt (no fixed-step accumulator).
  return impl_->world->stepSimulation(impl_->dt, 0);
}

long BulletCloth::spring_count() const { return impl_->body->m_links.size(); }

double BulletCloth::max_displacement_m(bool* finite) const {
  double best = 0.0;
  bool ok = true;
  const auto& nodes = impl_->body->m_nodes;
  for (int i = 0; i < nodes.size(); ++i) {
    const btVector3 d = nodes[i].m_x - impl_->x0[i];
    const double len = d.length();
    if (!std::isfinite(len)) ok = false;
    if (len > best) best = len;
  }
  if (finite) *finite = ok;
  return best;
}

double BulletCloth::free_edge_dz_m() const {
  const int i = (impl_->rows - 1) * impl_->cols + impl_->cols / 2;
  return impl_->body->m_nodes[i].m_x.z() - impl_->x0[i].z();
}

}  // namespace bench
}  // namespace mass_spring_sim
