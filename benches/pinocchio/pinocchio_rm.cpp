// Pinocchio baseline timing for the reflected-mass computation of rmplan.
//
//   pinocchio_rm URDF TIP_FRAME N_CONFIGS [LOCK_JOINT ...]
//   pinocchio_rm --eval=q0,q1,... URDF TIP_FRAME [LOCK_JOINT ...]
//
// Loads URDF (locked joints fixed at 0 through buildReducedModel), draws N_CONFIGS
// configurations (uniform in [-pi, pi], clamped to the joint limits, fixed seed) and times,
// per configuration:
//
//   jm_chol  computeFrameJacobian(LOCAL_WORLD_ALIGNED) + crba + Eigen LLT of M
//            + solve M y = Jv^T u + rm = 1 / (u^T Jv y), for u = x axis of the base.
//            This is "rm_total", the number the rmplan side is compared with.
//   jm       computeFrameJacobian + crba only.
//   jm_chol_world (extra) the same result as jm_chol with a single kinematic pass:
//            crba(Convention::WORLD) also fills data.oMi and the world joint Jacobians
//            data.J, so getFrameJacobian needs no further forward kinematics.
//
// Each timing runs the loop over all configurations enough times to last >= 0.5 s and
// reports the best of 5 such rounds, in ns per configuration. Output is one JSON line:
//   {"robot", "n_dof", "ns_jm_chol", "ns_jm", "checksum", ...extra fields}
// checksum = sum over the N configurations of rm(u = x) (computed once, outside timing).
//
// With --eval the program prints, for one configuration, the tip position and rm along
// x, y, z as JSON (used to check against tests/fixtures/pinocchio_*.json).

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/multibody.hpp>  // Pinocchio 4 layout: Model/Data live behind this header
#include <pinocchio/parsers/urdf.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using pinocchio::Data;
using pinocchio::FrameIndex;
using pinocchio::Model;

// crba only fills the upper triangle of M: the factorisation must read the upper one.
using Llt = Eigen::LLT<Eigen::MatrixXd, Eigen::Upper>;

constexpr double kMinSeconds = 0.5;
constexpr int kRounds = 5;
constexpr std::uint64_t kSeed = 0x726d706c616eULL;  // "rmplan"

// Workspace shared by all kernels: no allocation inside the timed loops.
struct Work {
  Data data;
  pinocchio::Data::Matrix6x J;
  Llt llt;
  Eigen::VectorXd v, y;

  explicit Work(const Model& model)
      : data(model), J(pinocchio::Data::Matrix6x::Zero(6, model.nv)), llt(model.nv),
        v(model.nv), y(model.nv) {}
};

// rm(u = x axis) from J (LOCAL_WORLD_ALIGNED frame Jacobian) and the upper triangle of M.
inline double rm_x_from_jm(Work& w) {
  w.llt.compute(w.data.M);
  w.v = w.J.row(0).transpose();  // Jv^T u with u = e_x
  w.y = w.v;
  w.llt.solveInPlace(w.y);
  return 1.0 / w.v.dot(w.y);
}

// (1) jm_chol / rm_total
inline double kernel_jm_chol(const Model& m, Work& w, FrameIndex tip, const Eigen::VectorXd& q) {
  pinocchio::computeFrameJacobian(m, w.data, q, tip, pinocchio::LOCAL_WORLD_ALIGNED, w.J);
  pinocchio::crba(m, w.data, q);
  return rm_x_from_jm(w);
}

// (2) jm: Jacobian + mass matrix only
inline double kernel_jm(const Model& m, Work& w, FrameIndex tip, const Eigen::VectorXd& q) {
  pinocchio::computeFrameJacobian(m, w.data, q, tip, pinocchio::LOCAL_WORLD_ALIGNED, w.J);
  pinocchio::crba(m, w.data, q);
  return w.J(0, 0) + w.data.M(0, 0);
}

// (extra) single kinematic pass: crba in WORLD convention, then the frame Jacobian from data.J
inline double kernel_jm_chol_world(const Model& m, Work& w, FrameIndex tip,
                                   const Eigen::VectorXd& q) {
  pinocchio::crba(m, w.data, q, pinocchio::Convention::WORLD);
  pinocchio::getFrameJacobian(m, w.data, tip, pinocchio::LOCAL_WORLD_ALIGNED, w.J);
  return rm_x_from_jm(w);
}

volatile double g_sink = 0.0;

// Best-of-kRounds time per configuration, in ns, each round lasting >= kMinSeconds.
template <class Kernel>
double time_kernel(Kernel kernel, const Model& m, Work& w, FrameIndex tip,
                   const std::vector<Eigen::VectorXd>& qs) {
  using clock = std::chrono::steady_clock;
  auto run = [&](long reps) {
    double acc = 0.0;
    const auto t0 = clock::now();
    for (long r = 0; r < reps; ++r)
      for (const auto& q : qs) acc += kernel(m, w, tip, q);
    const auto t1 = clock::now();
    g_sink = g_sink + acc;
    return std::chrono::duration<double>(t1 - t0).count();
  };
  long reps = 1;
  double t = run(reps);  // also warms caches
  while (t < kMinSeconds) {
    const double scale = t > 0.0 ? 1.2 * kMinSeconds / t : 10.0;
    reps = std::max(reps + 1, static_cast<long>(std::ceil(reps * std::min(scale, 10.0))));
    t = run(reps);
  }
  double best = t;
  for (int r = 1; r < kRounds; ++r) best = std::min(best, run(reps));
  return best / (static_cast<double>(reps) * qs.size()) * 1e9;
}

Model load_model(const std::string& urdf, const std::vector<std::string>& locked) {
  Model full;
  pinocchio::urdf::buildModel(urdf, full);
  if (locked.empty()) return full;
  std::vector<pinocchio::JointIndex> ids;
  for (const auto& name : locked) {
    if (!full.existJointName(name)) throw std::runtime_error("no joint named " + name);
    ids.push_back(full.getJointId(name));
  }
  const Eigen::VectorXd q_ref = Eigen::VectorXd::Zero(full.nq);  // lock at 0
  return pinocchio::buildReducedModel(full, ids, q_ref);
}

std::vector<Eigen::VectorXd> random_configs(const Model& m, long n) {
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> uni(-M_PI, M_PI);
  std::vector<Eigen::VectorXd> qs;
  qs.reserve(n);
  for (long i = 0; i < n; ++i) {
    Eigen::VectorXd q(m.nq);
    for (int k = 0; k < m.nq; ++k)
      q[k] = std::clamp(uni(rng), m.lowerPositionLimit[k], m.upperPositionLimit[k]);
    qs.push_back(q);
  }
  return qs;
}

// One configuration per line, whitespace-separated, nq values each (blank lines skipped).
std::vector<Eigen::VectorXd> read_configs(const std::string& path, const Model& m) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::vector<Eigen::VectorXd> qs;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    Eigen::VectorXd q(m.nq);
    int k = 0;
    double v;
    while (ls >> v) {
      if (k >= m.nq) throw std::runtime_error(path + ": too many values on a line");
      q[k++] = v;
    }
    if (k == 0) continue;
    if (k != m.nq) throw std::runtime_error(path + ": expected " + std::to_string(m.nq) + " values a line");
    qs.push_back(q);
  }
  if (qs.empty()) throw std::runtime_error(path + ": no configurations");
  return qs;
}

std::string basename(const std::string& path) {
  const auto pos = path.find_last_of('/');
  return pos == std::string::npos ? path : path.substr(pos + 1);
}

std::string json_double(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

int usage() {
  std::fprintf(stderr,
               "usage: pinocchio_rm URDF TIP_FRAME (N_CONFIGS | CONFIG_FILE) [LOCK_JOINT ...]\n"
               "       pinocchio_rm --eval=q0,q1,... URDF TIP_FRAME [LOCK_JOINT ...]\n");
  return 2;
}

int eval_mode(const std::string& qlist, const Model& m, FrameIndex tip) {
  Eigen::VectorXd q(m.nq);
  std::stringstream ss(qlist);
  std::string item;
  int k = 0;
  while (std::getline(ss, item, ',')) {
    if (k >= m.nq) throw std::runtime_error("--eval: too many values");
    q[k++] = std::stod(item);
  }
  if (k != m.nq) throw std::runtime_error("--eval: expected " + std::to_string(m.nq) + " values");

  Work w(m);
  kernel_jm_chol(m, w, tip, q);
  pinocchio::updateFramePlacement(m, w.data, tip);
  const Eigen::Vector3d p = w.data.oMf[tip].translation();
  Llt llt(w.data.M);
  std::string out = "{\"n_dof\": " + std::to_string(m.nv) + ", \"tip_position\": [" +
                    json_double(p.x()) + ", " + json_double(p.y()) + ", " + json_double(p.z()) +
                    "], \"rm_xyz\": [";
  for (int a = 0; a < 3; ++a) {
    const Eigen::VectorXd v = w.J.row(a).transpose();
    out += json_double(1.0 / v.dot(llt.solve(v))) + (a < 2 ? ", " : "]}");
  }
  std::printf("%s\n", out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::vector<std::string> args(argv + 1, argv + argc);
    std::string eval_q;
    if (!args.empty() && args[0].rfind("--eval=", 0) == 0) {
      eval_q = args[0].substr(7);
      args.erase(args.begin());
      if (args.size() < 2) return usage();
      const Model m = load_model(args[0], {args.begin() + 2, args.end()});
      if (!m.existFrame(args[1])) throw std::runtime_error("no frame named " + args[1]);
      return eval_mode(eval_q, m, m.getFrameId(args[1]));
    }
    if (args.size() < 3) return usage();
    const std::string urdf = args[0], tip_name = args[1];
    const Model m = load_model(urdf, {args.begin() + 3, args.end()});
    if (!m.existFrame(tip_name)) throw std::runtime_error("no frame named " + tip_name);
    const FrameIndex tip = m.getFrameId(tip_name);
    // The third argument is a configuration file (shared with the rmplan benchmark) or a count.
    std::vector<Eigen::VectorXd> qs;
    if (std::ifstream(args[2]).good()) {
      qs = read_configs(args[2], m);
    } else {
      const long count = std::stol(args[2]);
      if (count <= 0) throw std::runtime_error("N_CONFIGS must be positive");
      qs = random_configs(m, count);
    }
    const long n = static_cast<long>(qs.size());

    Work w(m);
    // Checksum, and a cross-check of the single-pass variant against the reference path.
    double checksum = 0.0, max_rel_diff = 0.0;
    for (const auto& q : qs) {
      const double a = kernel_jm_chol(m, w, tip, q);
      const double b = kernel_jm_chol_world(m, w, tip, q);
      checksum += a;
      max_rel_diff = std::max(max_rel_diff, std::abs(a - b) / std::abs(a));
    }
    if (!(max_rel_diff < 1e-9))
      throw std::runtime_error("WORLD-convention variant disagrees: " + json_double(max_rel_diff));

    const double ns_jm_chol = time_kernel(kernel_jm_chol, m, w, tip, qs);
    const double ns_jm = time_kernel(kernel_jm, m, w, tip, qs);
    const double ns_world = time_kernel(kernel_jm_chol_world, m, w, tip, qs);

    std::printf(
        "{\"robot\": \"%s\", \"n_dof\": %d, \"ns_jm_chol\": %.2f, \"ns_jm\": %.2f, "
        "\"checksum\": %s, \"ns_rm_total\": %.2f, \"ns_jm_chol_world\": %.2f, "
        "\"n_configs\": %ld, \"tip\": \"%s\"}\n",
        basename(urdf).c_str(), m.nv, ns_jm_chol, ns_jm, json_double(checksum).c_str(),
        ns_jm_chol, ns_world, n, tip_name.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pinocchio_rm: %s\n", e.what());
    return 1;
  }
}
