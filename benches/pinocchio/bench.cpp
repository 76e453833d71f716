// Pinocchio's side of the dynamics comparison: times RNEA, CRBA, the Coriolis matrix, gravity
// and ABA on the arms `models.py` wrote (the same arms as rmc's built-in models, checked there
// against rmc at the benchmark state), the way criterion times rmc's (its warm-up, linear
// sampling and median, re-implemented in median_ns), at the benchmark state, the inputs opaque
// to the optimiser.
//
//     bench MODEL_DIR OUT_JSON [MEASURE_SECONDS]
//
// Pinocchio is used header-only here (no PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION): the
// algorithms are compiled in this translation unit with the flags run.sh gives (-O3
// -march=native), as the reference figures in ../shared/reference/dynamics.md were made. The
// model is rebuilt with Model::addJoint from the exported joints and checked again against
// Pinocchio's own values from models.py before anything is timed.
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace pin = pinocchio;
using Vec = Eigen::VectorXd;

struct Loaded {
  pin::Model model;
  Vec q, qd, qdd;
  std::map<std::string, std::vector<double>> expect;
};

static std::vector<double> numbers(std::istringstream &in) {
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

static Vec vec(const std::vector<double> &v) {
  return Eigen::Map<const Vec>(v.data(), static_cast<Eigen::Index>(v.size()));
}

static Loaded load(const std::string &path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot read " + path);
  Loaded l;
  std::string line, kind;
  pin::JointIndex last = 0;
  std::string jtype, jname;
  int parent = 0;
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  pin::SE3 placement = pin::SE3::Identity();
  while (std::getline(f, line)) {
    std::istringstream in(line);
    in >> kind;
    if (kind == "nv") {
      continue;
    } else if (kind == "gravity") {
      auto g = numbers(in);
      l.model.gravity.linear() = Eigen::Vector3d(g.at(0), g.at(1), g.at(2));
    } else if (kind == "joint") {
      double ax, ay, az;
      in >> jtype >> parent >> ax >> ay >> az >> jname;
      axis = Eigen::Vector3d(ax, ay, az);
    } else if (kind == "placement") {
      auto p = numbers(in);
      Eigen::Matrix3d r;
      r << p.at(0), p.at(1), p.at(2), p.at(3), p.at(4), p.at(5), p.at(6), p.at(7), p.at(8);
      placement = pin::SE3(r, Eigen::Vector3d(p.at(9), p.at(10), p.at(11)));
      auto add = [&](const auto &joint) { last = l.model.addJoint(parent, joint, placement, jname); };
      if (jtype == "RX") add(pin::JointModelRX());
      else if (jtype == "RY") add(pin::JointModelRY());
      else if (jtype == "RZ") add(pin::JointModelRZ());
      else if (jtype == "PX") add(pin::JointModelPX());
      else if (jtype == "PY") add(pin::JointModelPY());
      else if (jtype == "PZ") add(pin::JointModelPZ());
      else if (jtype == "RU") add(pin::JointModelRevoluteUnaligned(axis));
      else if (jtype == "PU") add(pin::JointModelPrismaticUnaligned(axis));
      else throw std::runtime_error(path + ": unknown joint type " + jtype);
    } else if (kind == "inertia") {
      auto y = numbers(in);
      Eigen::Matrix3d i;
      i << y.at(4), y.at(5), y.at(6), y.at(5), y.at(7), y.at(8), y.at(6), y.at(8), y.at(9);
      l.model.appendBodyToJoint(last, pin::Inertia(y.at(0), Eigen::Vector3d(y.at(1), y.at(2), y.at(3)), i),
                                pin::SE3::Identity());
    } else if (kind == "armature") {
      double a;
      in >> a;
      l.model.armature.conservativeResize(l.model.nv);
      l.model.armature[l.model.nv - 1] = a;
    } else if (kind == "q" || kind == "qd" || kind == "qdd") {
      Vec v = vec(numbers(in));
      (kind == "q" ? l.q : kind == "qd" ? l.qd : l.qdd) = v;
    } else if (kind.rfind("expect_", 0) == 0) {
      l.expect[kind.substr(7)] = numbers(in);
    }
  }
  return l;
}

// Largest relative difference between Pinocchio's value here and the one models.py recorded.
static double differs(const Eigen::MatrixXd &got, const std::vector<double> &want) {
  if (static_cast<size_t>(got.size()) != want.size()) return INFINITY;
  double scale = 1.0, worst = 0.0;
  for (double w : want) scale = std::max(scale, std::fabs(w));
  for (Eigen::Index i = 0; i < got.rows(); ++i)
    for (Eigen::Index j = 0; j < got.cols(); ++j)
      worst = std::max(worst, std::fabs(got(i, j) - want[static_cast<size_t>(i * got.cols() + j)]));
  return worst / scale;
}

// Criterion's measurement (0.5.x, as benches/dynamics.rs configures it: warm-up 0.5 s,
// measurement `seconds`, 100 samples, linear sampling), so that both sides are timed the same
// way — and are equally exposed to preemption on a loaded machine, which lengthens long
// samples more than short ones: warm up with doubling batches until 0.5 s have passed, then
// sample k = 1..100 times d·k calls, d chosen for ~`seconds` in all; the result is the median
// of the samples' ns per call (criterion's `median` point estimate).
template <typename F>
static double median_ns(F &&f, double seconds) {
  using clock = std::chrono::steady_clock;
  auto since = [](clock::time_point t) { return std::chrono::duration<double, std::nano>(clock::now() - t).count(); };
  double warm_ns = 0.0;
  long warm_calls = 0;
  for (long n = 1; warm_ns < 0.5e9; n *= 2) {
    auto t = clock::now();
    for (long i = 0; i < n; ++i) f();
    warm_ns += since(t);
    warm_calls += n;
  }
  const long samples = 100;
  double per_call = warm_ns / static_cast<double>(warm_calls);
  long d = std::max(1L, static_cast<long>(std::ceil(seconds * 1e9 / (per_call * samples * (samples + 1) / 2))));
  std::vector<double> avg;
  for (long k = 1; k <= samples; ++k) {
    long n = d * k;
    auto t = clock::now();
    for (long i = 0; i < n; ++i) f();
    avg.push_back(since(t) / static_cast<double>(n));
  }
  std::sort(avg.begin(), avg.end());
  return 0.5 * (avg[samples / 2 - 1] + avg[samples / 2]);
}

// Keeps a result alive without a store the compiler could drop.
template <typename T>
static inline void keep(const T &x) {
  asm volatile("" : : "g"(&x) : "memory");
}

// The input as criterion's black_box leaves it: the compiler must assume it changed.
template <typename T>
static inline const T &opaque(T &x) {
  asm volatile("" : "+m"(x) : : "memory");
  return x;
}

#ifndef RMC_PIN_FLAGS
#define RMC_PIN_FLAGS "?"
#endif

int main(int argc, char **argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s MODEL_DIR OUT_JSON [MEASURE_SECONDS]\n", argv[0]);
    return 2;
  }
  std::string dir = argv[1];
  double seconds = argc > 3 ? std::atof(argv[3]) : 2.0;
  const char *names[] = {"slotine-li-2link", "ur5", "panda"};
  std::ostringstream json;
  json << "{\n \"generator\": \"benches/pinocchio/bench.cpp\",\n \"pinocchio\": \"" << PINOCCHIO_VERSION
       << "\",\n \"compiler\": \"g++ " << __VERSION__ << "\",\n \"flags\": \"" << RMC_PIN_FLAGS
       << "\",\n \"unit\": \"ns per call, median of 100 criterion-style linear samples\",\n"
       << " \"models\": {";
  bool first = true;
  for (const char *name : names) {
    Loaded l;
    try {
      l = load(dir + "/" + name + ".model");
    } catch (const std::exception &e) {
      std::fprintf(stderr, "bench: %s\n", e.what());
      return 2;
    }
    pin::Model &model = l.model;
    pin::Data data(model);
    Vec tau = l.qdd;  // ABA's torque: the state's q̈, as rmc's criterion bench passes it.
    // The rebuilt model is Pinocchio's model of models.py.
    pin::crba(model, data, l.q);
    Eigen::MatrixXd m = data.M.triangularView<Eigen::Upper>();
    m.triangularView<Eigen::StrictlyLower>() = m.transpose().triangularView<Eigen::StrictlyLower>();
    Eigen::MatrixXd c = pin::computeCoriolisMatrix(model, data, l.q, l.qd);
    Eigen::MatrixXd g = pin::computeGeneralizedGravity(model, data, l.q);
    Eigen::MatrixXd r = pin::rnea(model, data, l.q, l.qd, l.qdd);
    Eigen::MatrixXd a = pin::aba(model, data, l.q, l.qd, tau);
    double worst = std::max({differs(m, l.expect["M"]), differs(c, l.expect["C"]), differs(g.transpose(), l.expect["G"]),
                             differs(r.transpose(), l.expect["rnea"]), differs(a.transpose(), l.expect["aba"])});
    if (!(worst < 1e-9)) {
      std::fprintf(stderr, "bench: %s: the rebuilt model differs from models.py's by %.3e\n", name, worst);
      return 1;
    }
    Vec q = l.q, qd = l.qd, qdd = l.qdd;
    std::fprintf(stderr, "bench: %s (%d joints), rebuilt model checked (%.1e); timing ...\n", name, model.nv, worst);
    // Pinocchio's defaults: crba and aba in Convention::LOCAL; crba fills M's upper triangle
    // only (rmc's crba fills both), computeCoriolisMatrix the whole C.
    double t_rnea = median_ns([&] { keep(pin::rnea(model, data, opaque(q), opaque(qd), opaque(qdd))); }, seconds);
    double t_crba = median_ns([&] { keep(pin::crba(model, data, opaque(q))); }, seconds);
    double t_cor = median_ns([&] { keep(pin::computeCoriolisMatrix(model, data, opaque(q), opaque(qd))); }, seconds);
    double t_grav = median_ns([&] { keep(pin::computeGeneralizedGravity(model, data, opaque(q))); }, seconds);
    double t_aba = median_ns([&] { keep(pin::aba(model, data, opaque(q), opaque(qd), opaque(tau))); }, seconds);
    std::fprintf(stderr, "bench: %s: rnea %.0f, crba %.0f, coriolis %.0f, gravity %.0f, aba %.0f ns\n", name, t_rnea,
                 t_crba, t_cor, t_grav, t_aba);
    json << (first ? "" : ",") << "\n  \"" << name << "\": {\"joints\": " << model.nv << ", \"rnea\": " << t_rnea
         << ", \"crba\": " << t_crba << ", \"coriolis_matrix\": " << t_cor << ", \"gravity\": " << t_grav
         << ", \"forward_aba\": " << t_aba << "}";
    first = false;
  }
  json << "\n }\n}\n";
  std::ofstream out(argv[2]);
  out << json.str();
  if (!out) {
    std::fprintf(stderr, "bench: cannot write %s\n", argv[2]);
    return 2;
  }
  return 0;
}
