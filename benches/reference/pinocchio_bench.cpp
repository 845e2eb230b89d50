// Pinocchio timed in C++ (no Python binding overhead) on simucap's body model.
// Build and run: see benches/dynamics_vs_pinocchio.sh (the model comes from
// pinocchio_model.py, saved with Model::saveToText). Usage: pinocchio_bench MODEL.txt [REPEAT] [NUMBER]
// Prints one line per algorithm: name, median per-call time over REPEAT loops of NUMBER calls (us).

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/serialization.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

using namespace pinocchio;

template <class F>
double median_us(F f, int repeat, int number) {
  std::vector<double> t;
  for (int r = 0; r < repeat; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < number; ++i) f();
    auto t1 = std::chrono::steady_clock::now();
    t.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() / number);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

int main(int argc, char** argv) {
  if (argc < 2) { std::fprintf(stderr, "usage: %s MODEL.txt [REPEAT] [NUMBER]\n", argv[0]); return 2; }
  int repeat = argc > 2 ? std::atoi(argv[2]) : 31;
  int number = argc > 3 ? std::atoi(argv[3]) : 20000;
  Model model;
  model.loadFromText(argv[1]);
  Data data(model);
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd q(model.nq), v(model.nv), a(model.nv);
  for (int i = 0; i < model.nq; ++i) q[i] = u(gen);
  // Normalise every quaternion: the root's (q[3..7]) and each spherical joint's.
  q.segment<4>(3).normalize();
  for (int i = 7; i + 4 <= model.nq; i += 4) q.segment<4>(i).normalize();
  q[1] = 1.0;
  for (int i = 0; i < model.nv; ++i) { v[i] = 2.0 * u(gen); a[i] = 5.0 * u(gen); }
  Eigen::VectorXd tau = rnea(model, data, q, v, a);
  Data::Matrix6x J(6, model.nv);
  J.setZero();
  computeJointJacobians(model, data, q);
  const JointIndex foot = model.getJointId("L_foot");
  double sink = 0;
  std::printf("rnea %.4f\n", median_us([&] { sink += rnea(model, data, q, v, a)[0]; }, repeat, number));
  std::printf("nle %.4f\n", median_us([&] { sink += nonLinearEffects(model, data, q, v)[0]; }, repeat, number));
  std::printf("crba %.4f\n", median_us([&] { sink += crba(model, data, q)(0, 0); }, repeat, number));
  std::printf("aba %.4f\n", median_us([&] { sink += aba(model, data, q, v, tau)[0]; }, repeat, number));
  std::printf("forward_kinematics %.4f\n", median_us([&] { forwardKinematics(model, data, q); sink += data.oMi[foot].translation()[0]; }, repeat, number));
  // Reading one joint's Jacobian out of the ones computeJointJacobians precomputed (a copy; not
  // the same work as simucap's frame_jacobian, which builds the columns from the placements).
  std::printf("frame_jacobian_foot %.4f\n", median_us([&] { getJointJacobian(model, data, foot, LOCAL_WORLD_ALIGNED, J); sink += J(0, 0); }, repeat, number));
  std::fprintf(stderr, "(checksum %g)\n", sink);
  return 0;
}
