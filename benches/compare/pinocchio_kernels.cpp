// Pinocchio's side of benches/compare: the same kernels as robocal's
// `kernels` example, on the same configurations, timed the same way
// (thread CPU time, median over sweeps).
//
//   pinocchio_kernels URDF CONFIGS.csv OP SWEEPS TIP
//
// OP: pose (forwardKinematics + updateFramePlacement of TIP) or jacobian
// (computeFrameJacobian of TIP, LOCAL_WORLD_ALIGNED: FK and the 6 x n
// Jacobian of the frame's origin in the world axes, as robocal's). SWEEPS
// "untimed:K" runs K sweeps untimed, for instruction counts.
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

static double thread_ns() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) * 1e9 + double(t.tv_nsec);
}

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: pinocchio_kernels URDF CONFIGS.csv OP SWEEPS TIP\n");
    return 2;
  }
  pinocchio::Model model;
  pinocchio::urdf::buildModel(argv[1], model);
  pinocchio::Data data(model);
  const std::string op = argv[3];
  const std::string sweeps_arg = argv[4];
  const bool untimed = sweeps_arg.rfind("untimed:", 0) == 0;
  const int sweeps = std::stoi(untimed ? sweeps_arg.substr(8) : sweeps_arg);
  const auto frame = model.getFrameId(argv[5]);
  if (frame >= model.frames.size()) {
    std::fprintf(stderr, "no frame %s\n", argv[5]);
    return 2;
  }
  std::ifstream in(argv[2]);
  std::string line;
  std::getline(in, line);  // header
  std::vector<Eigen::VectorXd> qs;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(ss, cell, ',')) v.push_back(std::stod(cell));
    if (int(v.size()) != model.nq) {
      std::fprintf(stderr, "%zu values for nq = %d\n", v.size(), model.nq);
      return 2;
    }
    qs.push_back(Eigen::Map<Eigen::VectorXd>(v.data(), v.size()));
  }
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model.nv);
  double acc = 0.0;
  auto sweep = [&]() {
    for (const auto& q : qs) {
      if (op == "pose") {
        pinocchio::forwardKinematics(model, data, q);
        acc += pinocchio::updateFramePlacement(model, data, frame).translation()[0];
      } else {
        pinocchio::computeFrameJacobian(model, data, q, frame, pinocchio::LOCAL_WORLD_ALIGNED, J);
        acc += J(0, 0) + data.oMf[frame].translation()[0];
      }
    }
  };
  if (untimed) {
    for (int k = 0; k < sweeps; ++k) sweep();
    std::printf("%s calls=%zu acc=%g\n", op.c_str(), qs.size(), acc);
    return 0;
  }
  std::vector<double> per_call;
  for (int k = 0; k < sweeps; ++k) {
    const double t0 = thread_ns();
    sweep();
    per_call.push_back((thread_ns() - t0) / double(qs.size()));
  }
  std::sort(per_call.begin(), per_call.end());
  std::printf("%s calls=%zu median_ns=%.1f min_ns=%.1f acc=%g\n", op.c_str(), qs.size(),
              per_call[per_call.size() / 2], per_call[0], acc);
  return 0;
}
