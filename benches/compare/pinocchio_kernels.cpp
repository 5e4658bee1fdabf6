// Pinocchio's side of benches/compare: the same kernels as robocal's
// `kernels` example, on the same configurations, timed the same way
// (thread CPU time, median over sweeps).
//
//   pinocchio_kernels URDF CONFIGS.csv OP SWEEPS TIP
//
// OP: pose (forwardKinematics + updateFramePlacement of TIP) or jacobian
// (computeFrameJacobian of TIP, LOCAL_WORLD_ALIGNED: FK and the 6 x n
// Jacobian of the frame's origin in the world axes, as robocal's). SWEEPS
// "untimed:K" runs K sweeps untimed, for instruction counts. CONFIGS.csv's
// header names the chain's joints; the model's other joints (a gripper's
// fingers) are locked at 0 with buildReducedModel, so that both sides
// compute the same chain.
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/model.hpp>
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
  std::ifstream in(argv[2]);
  std::string line;
  std::getline(in, line);  // header: the chain's joints
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) names.push_back(cell);
  }
  pinocchio::Model full;
  pinocchio::urdf::buildModel(argv[1], full);
  std::vector<pinocchio::JointIndex> locked;
  for (pinocchio::JointIndex j = 1; j < pinocchio::JointIndex(full.njoints); ++j)
    if (std::find(names.begin(), names.end(), full.names[j]) == names.end()) locked.push_back(j);
  const pinocchio::Model model =
      pinocchio::buildReducedModel(full, locked, pinocchio::neutral(full));
  pinocchio::Data data(model);
  // Column k of the file is joint names[k]; its place in q.
  std::vector<int> slot;
  for (const auto& n : names) {
    if (!model.existJointName(n)) {
      std::fprintf(stderr, "no joint %s\n", n.c_str());
      return 2;
    }
    slot.push_back(model.joints[model.getJointId(n)].idx_q());
  }
  const std::string op = argv[3];
  const std::string sweeps_arg = argv[4];
  const bool untimed = sweeps_arg.rfind("untimed:", 0) == 0;
  const int sweeps = std::stoi(untimed ? sweeps_arg.substr(8) : sweeps_arg);
  const auto frame = model.getFrameId(argv[5]);
  if (frame >= model.frames.size()) {
    std::fprintf(stderr, "no frame %s\n", argv[5]);
    return 2;
  }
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
    Eigen::VectorXd q(model.nq);
    for (size_t k = 0; k < v.size(); ++k) q[slot[k]] = v[k];
    qs.push_back(q);
  }
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model.nv);
  double acc = 0.0;
  auto sweep = [&]() {
    acc = 0.0;  // the sum of the last sweep, as robocal's side prints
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
    std::printf("%s calls=%zu acc=%.6e\n", op.c_str(), qs.size(), acc);
    return 0;
  }
  std::vector<double> per_call;
  for (int k = 0; k < sweeps; ++k) {
    const double t0 = thread_ns();
    sweep();
    per_call.push_back((thread_ns() - t0) / double(qs.size()));
  }
  std::sort(per_call.begin(), per_call.end());
  std::printf("%s calls=%zu median_ns=%.1f min_ns=%.1f acc=%.6e\n", op.c_str(), qs.size(),
              per_call[per_call.size() / 2], per_call[0], acc);
  return 0;
}
