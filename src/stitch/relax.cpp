#include "stitch/relax.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <thread>

namespace knit {
namespace {

using Vec3 = Eigen::Vector3d;

// Residual w * D_k: stay near the template.
class AnchorCost final : public ceres::SizedCostFunction<3, 3> {
 public:
  explicit AnchorCost(double w) : w_(w) {}
  bool Evaluate(double const* const* x, double* r, double** J) const override {
    for (int i = 0; i < 3; ++i) r[i] = w_ * x[0][i];
    if (J && J[0]) {
      std::fill(J[0], J[0] + 9, 0.0);
      for (int i = 0; i < 3; ++i) J[0][4 * i] = w_;
    }
    return true;
  }

 private:
  double w_;
};

// Residual w (D_k - D_k'), D_k' the displacement at the start of the round: a proximal term
// that keeps one round's step within the distance its contact search covered.
class StepCost final : public ceres::SizedCostFunction<3, 3> {
 public:
  StepCost(const double* start, double w) : start_(start), w_(w) {}
  bool Evaluate(double const* const* x, double* r, double** J) const override {
    for (int i = 0; i < 3; ++i) r[i] = w_ * (x[0][i] - start_[i]);
    if (J && J[0]) {
      std::fill(J[0], J[0] + 9, 0.0);
      for (int i = 0; i < 3; ++i) J[0][4 * i] = w_;
    }
    return true;
  }

 private:
  const double* start_;
  double w_;
};

// Residual w (D_{k-1} - 2 D_k + D_{k+1}): the second difference of the control polygon (its
// bending) changes no more than it must; the displacement is linear, so this is the change.
class BendCost final : public ceres::SizedCostFunction<3, 3, 3, 3> {
 public:
  explicit BendCost(double w) : w_(w) {}
  bool Evaluate(double const* const* x, double* r, double** J) const override {
    for (int i = 0; i < 3; ++i) r[i] = w_ * (x[0][i] - 2 * x[1][i] + x[2][i]);
    const double c[3] = {w_, -2 * w_, w_};
    for (int b = 0; b < 3; ++b)
      if (J && J[b]) {
        std::fill(J[b], J[b] + 9, 0.0);
        for (int i = 0; i < 3; ++i) J[b][4 * i] = c[b];
      }
    return true;
  }

 private:
  double w_;
};

// Residual w (|P_{k+1} - P_k| - L_k): each control segment keeps its template length.
class LengthCost final : public ceres::SizedCostFunction<1, 3, 3> {
 public:
  LengthCost(const Vec3& templ, double length, double w) : e0_(templ), len_(length), w_(w) {}
  bool Evaluate(double const* const* x, double* r, double** J) const override {
    const Vec3 e = e0_ + Vec3(x[1][0] - x[0][0], x[1][1] - x[0][1], x[1][2] - x[0][2]);
    const double n = std::max(e.norm(), 1e-12);
    r[0] = w_ * (n - len_);
    for (int i = 0; i < 3; ++i) {
      if (J && J[0]) J[0][i] = -w_ * e[i] / n;
      if (J && J[1]) J[1][i] = w_ * e[i] / n;
    }
    return true;
  }

 private:
  Vec3 e0_;
  double len_, w_;
};

// Residual w max(0, T - |X_a - X_b|) at two points of the relaxed curves, each a template
// point plus a Catmull-Rom combination of control displacements: X_a - X_b = delta0 +
// sum_k c_k D_k over the distinct control points involved.
class ContactCost final : public ceres::CostFunction {
 public:
  ContactCost(const Vec3& delta0, std::vector<double> coeff, double target, double w)
      : d0_(delta0), c_(std::move(coeff)), target_(target), w_(w) {
    set_num_residuals(1);
    for (size_t k = 0; k < c_.size(); ++k) mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* x, double* r, double** J) const override {
    Vec3 d = d0_;
    for (size_t k = 0; k < c_.size(); ++k) d += c_[k] * Vec3(x[k][0], x[k][1], x[k][2]);
    const double n = d.norm();
    const bool active = n < target_;
    r[0] = active ? w_ * (target_ - n) : 0.0;
    if (J) {
      const Vec3 g = active && n > 1e-12 ? Vec3(-w_ * d / n) : Vec3::Zero();
      for (size_t k = 0; k < c_.size(); ++k)
        if (J[k])
          for (int i = 0; i < 3; ++i) J[k][i] = g[i] * c_[k];
    }
    return true;
  }

 private:
  Vec3 d0_;
  std::vector<double> c_;
  double target_, w_;
};

double totalLength(const Polylines& rows) {
  double L = 0;
  for (const auto& r : rows)
    for (size_t i = 1; i < r.size(); ++i) L += (r[i] - r[i - 1]).norm();
  return L;
}

}  // namespace

int controlWeights(double t, int cps, int n, int index[4], double weight[4]) {
  const double x = std::clamp(t * cps, 0.0, double(n - 1));
  const int i = std::clamp(int(std::floor(x)), 0, n - 2);
  const double u = x - i, u2 = u * u, u3 = u2 * u;
  // Uniform Catmull-Rom on control points i-1 .. i+2.
  const double c[4] = {0.5 * (-u3 + 2 * u2 - u), 0.5 * (3 * u3 - 5 * u2 + 2), 0.5 * (-3 * u3 + 4 * u2 + u),
                       0.5 * (u3 - u2)};
  int count = 0;
  auto add = [&](int k, double w) {
    for (int m = 0; m < count; ++m)
      if (index[m] == k) {
        weight[m] += w;
        return;
      }
    index[count] = k;
    weight[count++] = w;
  };
  for (int q = 0; q < 4; ++q) {
    const int k = i - 1 + q;
    if (k < 0) {  // D_{-1} = 2 D_0 - D_1
      add(0, 2 * c[q]);
      add(1, -c[q]);
    } else if (k > n - 1) {  // D_n = 2 D_{n-1} - D_{n-2}
      add(n - 1, 2 * c[q]);
      add(n - 2, -c[q]);
    } else {
      add(k, c[q]);
    }
  }
  return count;
}

RelaxedPatch::RelaxedPatch(const Pattern& pattern, const LoopShape& shape, int rowBegin, int rowEnd, int cps)
    : pattern_(pattern), shape_(shape), rowBegin_(rowBegin), rowEnd_(rowEnd), cols_(pattern.cols), cps_(cps) {
  disp_.assign(std::max(0, rowEnd - rowBegin), std::vector<double>(3 * size_t(controlPoints()), 0.0));
}

Vec3 RelaxedPatch::point(int row, double t) const {
  Vec3 p = loopPoint(pattern_, shape_, row, t);
  int idx[4];
  double w[4];
  const int n = controlWeights(t, cps_, controlPoints(), idx, w);
  const auto& d = displacement(row);
  for (int m = 0; m < n; ++m) p += w[m] * Vec3(d[3 * idx[m]], d[3 * idx[m] + 1], d[3 * idx[m] + 2]);
  return p;
}

std::vector<Vec3> RelaxedPatch::rowCenterline(int row, int sps) const {
  if (sps <= 0) sps = shape_.samplesPerStitch;
  const int n = cols_ * sps;
  std::vector<Vec3> pts;
  pts.reserve(n + 1);
  for (int k = 0; k <= n; ++k) pts.push_back(point(row, double(k) / sps));
  return pts;
}

Polylines RelaxedPatch::rows(int sps) const {
  Polylines out;
  for (int r = rowBegin_; r < rowEnd_; ++r) out.push_back(rowCenterline(r, sps));
  return out;
}

RelaxedPatch relaxPatch(const Pattern& pattern, const LoopShape& shape, const RelaxOptions& o, int rowBegin, int rowEnd,
                        const ProgressFn& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  if (rowEnd < 0) rowEnd = pattern.rows;
  rowBegin = std::clamp(rowBegin, 0, pattern.rows);
  rowEnd = std::clamp(rowEnd, rowBegin, pattern.rows);
  RelaxedPatch rp(pattern, shape, rowBegin, rowEnd, o.controlPerStitch);
  const double r = o.yarnRadius, target = (o.contactDistance + o.margin) * r;
  const Polylines before = rp.rows();
  rp.stats.before = contactReport(before, r);
  const double lengthBefore = totalLength(before);
  const int nRows = rowEnd - rowBegin, n = rp.controlPoints(), cps = o.controlPerStitch, mps = o.measurePerStitch;

  std::vector<std::vector<double>> start(nRows, std::vector<double>(3 * size_t(n), 0.0));
  ceres::Problem::Options po;
  po.enable_fast_removal = true;
  ceres::Problem problem(po);
  // The template's control polygon: its segments' lengths are kept.
  for (int row = rowBegin; row < rowEnd; ++row) {
    std::vector<double>& d = rp.displacement(row);
    std::vector<Vec3> templ(n);
    for (int k = 0; k < n; ++k) templ[k] = loopPoint(pattern, shape, row, double(k) / cps);
    for (int k = 0; k < n; ++k) {
      problem.AddResidualBlock(new AnchorCost(o.anchorWeight), nullptr, &d[3 * k]);
      problem.AddResidualBlock(new StepCost(&start[row - rowBegin][3 * k], o.stepWeight), nullptr, &d[3 * k]);
      if (k + 1 < n) {
        const Vec3 e = templ[k + 1] - templ[k];
        problem.AddResidualBlock(new LengthCost(e, e.norm(), o.lengthWeight), nullptr, &d[3 * k], &d[3 * k + 3]);
      }
      if (k > 0 && k + 1 < n)
        problem.AddResidualBlock(new BendCost(o.bendWeight), nullptr, &d[3 * k - 3], &d[3 * k], &d[3 * k + 3]);
    }
  }

  ceres::Solver::Options so;
  // Conjugate gradients on the normal equations with a block Jacobi preconditioner: the
  // system is well conditioned (the step term bounds it), and on an 8x8 stockinette patch
  // this is 5x faster than sparse Cholesky, whose fill the contacts between rows make dense.
  so.linear_solver_type = ceres::CGNR;
  so.preconditioner_type = ceres::JACOBI;
  so.max_num_iterations = o.iterationsPerRound;
  so.num_threads = o.threads > 0 ? o.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.function_tolerance = 1e-7;

  std::vector<ceres::ResidualBlockId> contactBlocks;
  for (int round = 0; round < o.maxRounds && nRows > 0; ++round) {
    if (progress && !progress("relax", double(round) / o.maxRounds)) throw Cancelled{};
    for (int row = rowBegin; row < rowEnd; ++row) start[row - rowBegin] = rp.displacement(row);
    const Polylines measure = rp.rows(mps);
    // Pairs up to a quarter beyond the target: those that may become active in this solve.
    std::vector<SegmentPair> pairs = closeSegmentPairs(measure, o.searchFactor * target, adjacencyWindow(r));
    double closest = std::numeric_limits<double>::infinity();
    for (const auto& p : pairs) closest = std::min(closest, p.distance);
    if (closest >= (o.contactDistance + 0.5 * o.margin) * r) break;
    // One contact per segment and piece of other yarn (a quarter stitch of it): the closest
    // pair of each (curveA, segA, curveB, segB / bin), seen from both sides.
    const int bin = std::max(1, mps / 4);
    std::map<std::tuple<int, int, int, int>, size_t> best;
    for (size_t i = 0; i < pairs.size(); ++i) {
      const auto& p = pairs[i];
      for (const auto& key : {std::make_tuple(p.curveA, p.segA, p.curveB, p.segB / bin),
                              std::make_tuple(p.curveB, p.segB, p.curveA, p.segA / bin)}) {
        auto it = best.find(key);
        if (it == best.end() || pairs[it->second].distance > p.distance) best[key] = i;
      }
    }
    std::vector<size_t> chosen;
    for (const auto& kv : best) chosen.push_back(kv.second);
    std::sort(chosen.begin(), chosen.end());
    chosen.erase(std::unique(chosen.begin(), chosen.end()), chosen.end());

    // Only the control points within `activeStitches` of a contact closer than the target
    // move in this round; Ceres drops every residual whose blocks are all held constant, so
    // late rounds, with a few contacts left, cost little.
    std::vector<std::vector<char>> hot(nRows, std::vector<char>(n, 0));
    const int reach = o.activeStitches * cps;
    auto markHot = [&](int curve, double t) {
      const int k = int(std::lround(t * cps));
      for (int m = std::max(0, k - reach); m <= std::min(n - 1, k + reach); ++m) hot[curve][m] = 1;
    };
    for (size_t i : chosen) {
      const SegmentPair& p = pairs[i];
      if (p.distance >= target) continue;
      markHot(p.curveA, (p.segA + p.u) / mps);
      markHot(p.curveB, (p.segB + p.v) / mps);
    }
    for (int c = 0; c < nRows; ++c) {
      std::vector<double>& d = rp.displacement(rowBegin + c);
      for (int k = 0; k < n; ++k) {
        if (hot[c][k])
          problem.SetParameterBlockVariable(&d[3 * k]);
        else
          problem.SetParameterBlockConstant(&d[3 * k]);
      }
    }
    for (auto id : contactBlocks) problem.RemoveResidualBlock(id);
    contactBlocks.clear();
    for (size_t i : chosen) {
      const SegmentPair& p = pairs[i];
      if (!hot[p.curveA][std::clamp(int(std::lround((p.segA + p.u) / mps * cps)), 0, n - 1)] &&
          !hot[p.curveB][std::clamp(int(std::lround((p.segB + p.v) / mps * cps)), 0, n - 1)])
        continue;
      const int rowA = rowBegin + p.curveA, rowB = rowBegin + p.curveB;
      const double ta = (p.segA + p.u) / mps, tb = (p.segB + p.v) / mps;
      int ia[4], ib[4];
      double wa[4], wb[4];
      const int na = controlWeights(ta, cps, n, ia, wa), nb = controlWeights(tb, cps, n, ib, wb);
      std::vector<double*> blocks;
      std::vector<double> coeff;
      auto add = [&](double* blk, double w) {
        for (size_t m = 0; m < blocks.size(); ++m)
          if (blocks[m] == blk) {
            coeff[m] += w;
            return;
          }
        blocks.push_back(blk);
        coeff.push_back(w);
      };
      for (int m = 0; m < na; ++m) add(&rp.displacement(rowA)[3 * ia[m]], wa[m]);
      for (int m = 0; m < nb; ++m) add(&rp.displacement(rowB)[3 * ib[m]], -wb[m]);
      const Vec3 delta0 = loopPoint(pattern, shape, rowA, ta) - loopPoint(pattern, shape, rowB, tb);
      contactBlocks.push_back(
          problem.AddResidualBlock(new ContactCost(delta0, std::move(coeff), target, o.contactWeight), nullptr, blocks));
    }
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    rp.stats.rounds = round + 1;
    rp.stats.contacts = contactBlocks.size();
  }

  const Polylines after = rp.rows();
  rp.stats.after = contactReport(after, r);
  rp.stats.lengthChange = lengthBefore > 0 ? totalLength(after) / lengthBefore - 1 : 0;
  for (int row = rowBegin; row < rowEnd; ++row) {
    const auto& d = rp.displacement(row);
    for (int k = 0; k < n; ++k)
      rp.stats.maxDisplacement = std::max(rp.stats.maxDisplacement, Vec3(d[3 * k], d[3 * k + 1], d[3 * k + 2]).norm());
  }
  rp.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rp;
}

}  // namespace knit
