#include "mass_spring_sim/core/world_state.h"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "hash.h"
#include "mass_spring_sim/core/settings.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {

namespace {

constexpr char kMagic[8] = {'M', 'S', 'S', 'S', 'T', 'A', 'T', 'E'};
constexpr std::uint32_t kByteOrderTag = 0x01020304u;
// magic, version, tag, fingerprint, N, S, B, O, integrator, F
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 8 + 6 * 4;
// Fields an integrator carries between steps (Integrator::carried; one today, at most this).
constexpr std::int32_t kMaxCarried = 4;

struct Header {
  std::uint32_t version = 0, tag = 0;
  std::uint64_t fingerprint = 0;
  std::int32_t nodes = 0, springs = 0, bodies = 0, obstacles = 0, integrator = 0, carried = 0;
};

// Bytes after the header for these counts (the layout of write_body below).
std::size_t body_bytes(const Header& h) {
  const std::size_t n = static_cast<std::size_t>(h.nodes), s = static_cast<std::size_t>(h.springs);
  const std::size_t b = static_cast<std::size_t>(h.bodies),
                    o = static_cast<std::size_t>(h.obstacles);
  return 8 + 8                                          // time, step
         + 4 * 24 * n                                   // x, x_prev, v, target
         + 3 * n + s                                    // pinned, alive, grabbed, spring_alive
         + static_cast<std::size_t>(h.carried) * 24 * n  // carried fields
         + 8 + 1 + 8                                    // dt, auto, recovery scale
         + 16 * b                                       // stiffness and damping scales
         + 8 + 8 + 4                                    // c, safety factor, iterations
         + 3 * 8                                        // stability estimate
         + 16 * 8 * o                                   // obstacle poses
         + 8 + 4 + 1 + 8 + 8 + 4                        // blow-up detector, events
         + 8;                                           // checksum
}

class Writer {
 public:
  template <typename T>
  void value(const T& v) {
    out_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void matrix(const Matrix3Xd& m) {
    out_.append(reinterpret_cast<const char*>(m.data()), sizeof(double) * m.size());
  }
  void flags(const std::vector<std::uint8_t>& f) {
    out_.append(reinterpret_cast<const char*>(f.data()), f.size());
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  explicit Reader(const std::string& in) : in_(in) {}
  template <typename T>
  void value(T* v) {
    take(v, sizeof *v);
  }
  void matrix(Matrix3Xd* m, int n) {
    m->resize(3, n);
    take(m->data(), sizeof(double) * m->size());
  }
  void flags(std::vector<std::uint8_t>* f, std::size_t n) {
    f->resize(n);
    take(f->data(), n);
  }
  void skip(std::size_t n) {
    if (in_.size() - pos_ < n) ok_ = false;
    pos_ += ok_ ? n : 0;
  }
  bool ok() const { return ok_; }
  std::size_t position() const { return pos_; }

 private:
  void take(void* dst, std::size_t n) {
    if (!ok_ || in_.size() - pos_ < n) {
      ok_ = false;
      return;
    }
    std::memcpy(dst, in_.data() + pos_, n);
    pos_ += n;
  }
  const std::string& in_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

Status read_header(const Model& model, const std::string& bytes, Header* h) {
  if (bytes.size() < kHeaderBytes || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    return Status::error("not a mass_spring_sim state file");
  Reader r(bytes);
  char magic[8];
  r.value(&magic);
  r.value(&h->version);
  r.value(&h->tag);
  if (h->tag != kByteOrderTag)
    return Status::error("written on a machine of the other byte order");
  if (h->version != kStateFileVersion) {
    return Status::error("version " + std::to_string(h->version) + ", this build reads version " +
                         std::to_string(kStateFileVersion));
  }
  r.value(&h->fingerprint);
  for (std::int32_t* v : {&h->nodes, &h->springs, &h->bodies, &h->obstacles, &h->integrator,
                          &h->carried}) {
    r.value(v);
  }
  const std::uint64_t ours = model_fingerprint(model);
  if (h->fingerprint != ours || h->nodes != model.node_count() ||
      h->springs != model.spring_count() ||
      h->bodies != static_cast<std::int32_t>(model.bodies.size()) ||
      h->obstacles != static_cast<std::int32_t>(model.obstacles.size())) {
    std::ostringstream m;
    m << std::hex << "saved for another scene (fingerprint " << h->fingerprint << std::dec << ", "
      << h->nodes << " nodes, " << h->springs << " springs); this scene is " << std::hex << ours
      << std::dec << ", " << model.node_count() << " nodes, " << model.spring_count() << " springs";
    return Status::error(m.str());
  }
  if (h->carried < 0 || h->carried > kMaxCarried) {
    return Status::error("carried fields: " + std::to_string(h->carried) + ", at most " +
                         std::to_string(kMaxCarried) + " expected");
  }
  return Status::success();
}

Status decode(const Model& model, const std::string& bytes, WorldState* out) {
  Header h;
  if (Status st = read_header(model, bytes, &h); !st) return st;
  const std::size_t expected = kHeaderBytes + body_bytes(h);
  if (bytes.size() != expected) {
    return Status::error(std::to_string(bytes.size()) + " bytes, this scene's state has " +
                         std::to_string(expected) +
                         (bytes.size() < expected ? " (truncated)" : ""));
  }
  Fnv1a sum;
  sum.bytes(bytes.data(), bytes.size() - 8);
  std::uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  if (stored != sum.get()) return Status::error("checksum mismatch (the file is corrupted)");

  Reader r(bytes);
  r.skip(kHeaderBytes);
  const int n = model.node_count();
  WorldState w;
  w.integrator = static_cast<IntegratorType>(h.integrator);
  State& s = w.state;
  r.value(&s.time_s);
  r.value(&s.step);
  r.matrix(&s.x, n);
  r.matrix(&s.x_prev, n);
  r.matrix(&s.v, n);
  r.matrix(&s.target, n);
  r.flags(&s.pinned, n);
  r.flags(&s.alive, n);
  r.flags(&s.grabbed, n);
  r.flags(&s.spring_alive, model.springs.size());
  w.carried.resize(static_cast<std::size_t>(h.carried));
  for (Matrix3Xd& f : w.carried) r.matrix(&f, n);
  r.value(&w.time_step_s);
  std::uint8_t flag = 0;
  r.value(&flag);
  w.time_step_auto = flag != 0;
  r.value(&w.recovery_scale);
  w.stiffness_scale.resize(model.bodies.size());
  w.damping_scale.resize(model.bodies.size());
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    r.value(&w.stiffness_scale[b]);
    r.value(&w.damping_scale[b]);
  }
  r.value(&w.environment_damping_per_s);
  r.value(&w.safety_factor);
  r.value(&w.projective_iterations);
  r.value(&w.stability.omega_max_rad_per_s);
  r.value(&w.stability.damping_ratio);
  r.value(&w.stability.critical_time_step_s);
  w.obstacle_poses.resize(model.obstacles.size());
  for (Pose3d& pose : w.obstacle_poses) r.value(&pose.matrix());
  r.value(&w.monitor.last_check_energy_j);
  r.value(&w.monitor.growth_checks);
  r.value(&flag);
  w.monitor.energy_reference_pending = flag != 0;
  r.value(&w.monitor.reference_energy_j);
  r.value(&w.monitor.reference_scale_j);
  r.value(&w.monitor.instability_events);
  if (!r.ok() || r.position() != bytes.size() - 8) return Status::error("malformed (layout)");
  // The range of scenes and live tuning; World::set_state checks the other values.
  if (Status st = check_safety_factor(w.safety_factor); !st) return st;
  *out = std::move(w);
  return Status::success();
}

}  // namespace

std::size_t max_state_file_bytes(const Model& model) {
  Header h;
  h.nodes = model.node_count();
  h.springs = model.spring_count();
  h.bodies = static_cast<std::int32_t>(model.bodies.size());
  h.obstacles = static_cast<std::int32_t>(model.obstacles.size());
  h.carried = kMaxCarried;
  return kHeaderBytes + body_bytes(h);
}

std::string encode_state(const World& world) {
  const Model& model = world.model();
  const WorldState w = world.world_state();
  Writer out;
  out.bytes().append(kMagic, sizeof kMagic);
  out.value(static_cast<std::uint32_t>(kStateFileVersion));
  out.value(kByteOrderTag);
  out.value(model_fingerprint(model));
  out.value(static_cast<std::int32_t>(model.node_count()));
  out.value(static_cast<std::int32_t>(model.spring_count()));
  out.value(static_cast<std::int32_t>(model.bodies.size()));
  out.value(static_cast<std::int32_t>(model.obstacles.size()));
  out.value(static_cast<std::int32_t>(w.integrator));
  out.value(static_cast<std::int32_t>(w.carried.size()));
  const State& s = w.state;
  out.value(s.time_s);
  out.value(s.step);
  out.matrix(s.x);
  out.matrix(s.x_prev);
  out.matrix(s.v);
  out.matrix(s.target);
  out.flags(s.pinned);
  out.flags(s.alive);
  out.flags(s.grabbed);
  out.flags(s.spring_alive);
  for (const Matrix3Xd& f : w.carried) out.matrix(f);
  out.value(w.time_step_s);
  out.value(static_cast<std::uint8_t>(w.time_step_auto));
  out.value(w.recovery_scale);
  for (std::size_t b = 0; b < w.stiffness_scale.size(); ++b) {
    out.value(w.stiffness_scale[b]);
    out.value(w.damping_scale[b]);
  }
  out.value(w.environment_damping_per_s);
  out.value(w.safety_factor);
  out.value(static_cast<std::int32_t>(w.projective_iterations));
  out.value(w.stability.omega_max_rad_per_s);
  out.value(w.stability.damping_ratio);
  out.value(w.stability.critical_time_step_s);
  for (const Pose3d& pose : w.obstacle_poses) out.value(pose.matrix());
  out.value(w.monitor.last_check_energy_j);
  out.value(static_cast<std::int32_t>(w.monitor.growth_checks));
  out.value(static_cast<std::uint8_t>(w.monitor.energy_reference_pending));
  out.value(w.monitor.reference_energy_j);
  out.value(w.monitor.reference_scale_j);
  out.value(static_cast<std::int32_t>(w.monitor.instability_events));
  Fnv1a sum;
  sum.bytes(out.bytes().data(), out.bytes().size());
  out.value(sum.get());
  return std::move(out.bytes());
}

Status decode_state(const Model& model, const std::string& bytes, WorldState* out) {
  return decode(model, bytes, out);
}

Status save_state_file(const World& world, const std::string& path) {
  const std::string bytes = encode_state(world);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return Status::error("state file '" + path + "': cannot write '" + tmp + "'");
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    f.close();
    if (!f) {
      std::remove(tmp.c_str());
      return Status::error("state file '" + path + "': write failed");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return Status::error("state file '" + path + "': cannot rename the temporary file over it");
  }
  return Status::success("saved " + std::to_string(bytes.size()) + " bytes at step " +
                         std::to_string(world.state().step) + " to '" + path + "'");
}

Status load_state_file(World& world, const std::string& path) {
  const std::string prefix = "state file '" + path + "': ";
  std::ifstream f(path, std::ios::binary);
  if (!f) return Status::error(prefix + "cannot open");
  // The header first: the size it implies bounds what is read.
  std::string bytes(kHeaderBytes, '\0');
  f.read(&bytes[0], static_cast<std::streamsize>(kHeaderBytes));
  bytes.resize(static_cast<std::size_t>(f.gcount()));
  Header h;
  if (Status st = read_header(world.model(), bytes, &h); !st)
    return Status::error(prefix + st.message);
  const std::size_t expected = kHeaderBytes + body_bytes(h);
  bytes.resize(expected + 1);  // one more: a longer file is detected
  f.read(&bytes[kHeaderBytes], static_cast<std::streamsize>(expected + 1 - kHeaderBytes));
  bytes.resize(kHeaderBytes + static_cast<std::size_t>(f.gcount()));
  WorldState w;
  if (Status st = decode(world.model(), bytes, &w); !st) return Status::error(prefix + st.message);
  if (Status st = world.set_state(w); !st) return Status::error(prefix + st.message);
  return Status::success("loaded step " + std::to_string(world.state().step) + " from '" + path +
                         "'");
}

}  // namespace mass_spring_sim
