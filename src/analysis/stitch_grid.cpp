#include "analysis/stitch_grid.h"

#include <glpk.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <unordered_set>

#include "core/progress.h"

namespace knit {

namespace {

using Clock = std::chrono::steady_clock;

/// Candidate pixels bucketed on a coarse grid for rectangle queries.
struct Candidates {
  std::vector<cv::Point> pts;
  std::vector<float> score;
  int cell = 1, bx = 1, by = 1;
  cv::Point origin;
  std::vector<std::vector<int>> buckets;

  void index(const cv::Rect& area, int bucketSize) {
    cell = std::max(1, bucketSize);
    origin = area.tl();
    bx = area.width / cell + 1, by = area.height / cell + 1;
    buckets.assign(size_t(bx) * by, {});
    for (int i = 0; i < int(pts.size()); ++i)
      buckets[size_t((pts[i].y - origin.y) / cell) * bx + (pts[i].x - origin.x) / cell].push_back(i);
  }
  /// Sorted indices of the candidates with x in [x0, x1] and y in [y0, y1].
  void query(int x0, int y0, int x1, int y1, std::vector<int>& out) const {
    out.clear();
    const int u0 = std::max(0, (x0 - origin.x) / cell), u1 = std::min(bx - 1, (x1 - origin.x) / cell);
    const int v0 = std::max(0, (y0 - origin.y) / cell), v1 = std::min(by - 1, (y1 - origin.y) / cell);
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u)
        for (int i : buckets[size_t(v) * bx + u])
          if (pts[i].x >= x0 && pts[i].x <= x1 && pts[i].y >= y0 && pts[i].y <= y1) out.push_back(i);
    std::sort(out.begin(), out.end());
  }
};

struct VecHash {
  size_t operator()(const std::vector<int>& v) const {
    size_t h = v.size();
    for (int x : v) h = h * 1000003u ^ size_t(x);
    return h;
  }
};

/// Removes the rows another row implies, as sorted candidate sets without duplicates: with
/// `dropSubsets` a set inside another (at most one point in a set holds in each of its subsets,
/// Eq. 7's P_min), else a set around another (at least one point in a set holds in each of its
/// supersets, P_max and Eq. 8). The LP relaxation is the same, with fewer rows.
void dropImplied(std::vector<std::vector<int>>& sets, bool dropSubsets, int variables) {
  std::vector<std::vector<int>> having(static_cast<size_t>(variables));
  for (int k = 0; k < int(sets.size()); ++k)
    for (int v : sets[k]) having[size_t(v)].push_back(k);
  std::vector<char> drop(sets.size(), 0);
  for (int k = 0; k < int(sets.size()); ++k) {
    const auto& a = sets[size_t(k)];
    if (a.empty()) continue;
    if (dropSubsets) {
      // A superset of a holds a's rarest element.
      int rare = a[0];
      for (int v : a)
        if (having[size_t(v)].size() < having[size_t(rare)].size()) rare = v;
      for (int j : having[size_t(rare)])
        if (j != k && sets[size_t(j)].size() > a.size() &&
            std::includes(sets[size_t(j)].begin(), sets[size_t(j)].end(), a.begin(), a.end())) {
          drop[size_t(k)] = 1;
          break;
        }
    } else {
      // A subset of a begins with one of a's elements.
      for (size_t i = 0; i < a.size() && !drop[size_t(k)]; ++i)
        for (int j : having[size_t(a[i])])
          if (j != k && sets[size_t(j)][0] == a[i] && sets[size_t(j)].size() < a.size() &&
              std::includes(a.begin() + long(i), a.end(), sets[size_t(j)].begin(), sets[size_t(j)].end())) {
            drop[size_t(k)] = 1;
            break;
          }
    }
  }
  size_t w = 0;
  for (size_t k = 0; k < sets.size(); ++k)
    if (!drop[k]) {
      if (w != k) sets[w] = std::move(sets[k]);
      ++w;
    }
  sets.resize(w);
}

/// Candidate variables: local maxima of the score within a (2r+1)^2 neighbourhood (or every
/// pixel), inside `valid`.
Candidates findCandidates(const cv::Mat& score, const cv::Rect& valid, const StitchExtent& e, const GridOptions& o) {
  Candidates c;
  cv::Mat local;
  if (o.reduceCandidates) {
    const int r = o.candidateRadius > 0 ? o.candidateRadius : std::max(1, int(std::lround(std::min(e.wMin(), e.hMin()) / 6)));
    cv::dilate(score, local, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * r + 1, 2 * r + 1)));
  }
  for (int y = valid.y; y < valid.br().y; ++y)
    for (int x = valid.x; x < valid.br().x; ++x) {
      const float s = score.at<float>(y, x);
      if (o.reduceCandidates && (s <= 0 || s < local.at<float>(y, x))) continue;
      c.pts.emplace_back(x, y);
      c.score.push_back(s);
    }
  return c;
}

}  // namespace

const char* ilpStatusText(IlpStatus s) {
  switch (s) {
    case IlpStatus::NotRun: return "not run";
    case IlpStatus::Optimal: return "optimal";
    case IlpStatus::FeasibleGap: return "feasible (within the MIP gap)";
    case IlpStatus::FeasibleTimeLimit: return "feasible (time limit)";
    case IlpStatus::NoSolutionTimeLimit: return "no solution (time limit)";
    case IlpStatus::Infeasible: return "infeasible";
    case IlpStatus::TooFewCandidates: return "infeasible (fewer candidates than stitches)";
    case IlpStatus::EmptyRegion: return "infeasible (a w_max x h_max region without candidates)";
    case IlpStatus::EmptyCell: return "infeasible (a grid cell without candidates)";
  }
  return "not run";
}

std::vector<cv::Point> selectPoints(const cv::Mat& score, const cv::Rect& valid, const StitchExtent& e,
                                    const std::vector<cv::Rect>& cells, int count, const GridOptions& o,
                                    IlpStats* stats) {
  const auto t0 = Clock::now();
  IlpStats st;
  auto finish = [&](IlpStatus status) {
    st.status = status;
    st.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    if (stats) *stats = st;
  };
  CV_Assert(score.type() == CV_32F);
  if (o.keepGoing && !o.keepGoing()) throw Cancelled{};
  Candidates c = findCandidates(score, valid, e, o);
  const int wMin = std::max(1, int(std::floor(e.wMin()))), hMin = std::max(1, int(std::floor(e.hMin())));
  const int wMax = std::max(1, int(std::ceil(e.wMax()))), hMax = std::max(1, int(std::ceil(e.hMax())));
  c.index(valid, std::max(wMax, hMax));
  // A region of Eq. 7-8 can hold no local maximum (its best pixel has a higher neighbour just
  // outside it); its best pixel joins the candidates, so the reduction never loses feasibility.
  {
    std::vector<int> set;
    std::unordered_set<int64_t> added;
    auto repair = [&](const cv::Rect& r) {
      c.query(r.x, r.y, r.br().x - 1, r.br().y - 1, set);
      if (!set.empty() || r.area() == 0) return;
      cv::Point best;
      cv::minMaxLoc(score(r), nullptr, nullptr, nullptr, &best);
      best += r.tl();
      if (added.insert(int64_t(best.y) * score.cols + best.x).second) {
        c.pts.push_back(best);
        c.score.push_back(score.at<float>(best));
      }
    };
    for (int y = valid.y; y + hMax <= valid.br().y; ++y)
      for (int x = valid.x; x + wMax <= valid.br().x; ++x) repair(cv::Rect(x, y, wMax, hMax));
    for (const cv::Rect& g : cells) repair(g & valid);
    if (!added.empty()) c.index(valid, std::max(wMax, hMax));
  }
  st.variables = int(c.pts.size());
  if (int(c.pts.size()) < count) {
    finish(IlpStatus::TooFewCandidates);
    return {};
  }

  // Rows of the ILP as candidate sets; identical sets are one row.
  std::vector<std::vector<int>> atMostOne, atLeastOne;
  std::unordered_set<std::vector<int>, VecHash> seen;
  std::vector<int> set;
  // Eq. 7, P_min: at most one point in any w_min x h_min rectangle. The maximal sets of points
  // that fit in one are found from rectangles anchored at one candidate's x and another's y.
  std::vector<int> near;
  for (const cv::Point& a : c.pts) {
    c.query(a.x - wMin + 1, a.y - hMin + 1, a.x + wMin - 1, a.y, near);
    for (int j : near) {
      c.query(a.x, c.pts[j].y, a.x + wMin - 1, c.pts[j].y + hMin - 1, set);
      if (set.size() >= 2 && seen.insert(set).second) atMostOne.push_back(set);
    }
  }
  seen.clear();
  // Eq. 7, P_max: at least one point in every w_max x h_max rectangle inside the valid area.
  for (int y = valid.y; y + hMax <= valid.br().y; ++y)
    for (int x = valid.x; x + wMax <= valid.br().x; ++x) {
      c.query(x, y, x + wMax - 1, y + hMax - 1, set);
      if (set.empty() && o.elasticPenalty > 0) {
        ++st.unmetRows;
        continue;
      }
      if (set.empty()) {
        finish(IlpStatus::EmptyRegion);
        return {};
      }
      if (seen.insert(set).second) atLeastOne.push_back(set);
    }
  // Eq. 8: at least one point in each grid cell.
  for (const cv::Rect& g : cells) {
    c.query(g.x, g.y, g.br().x - 1, g.br().y - 1, set);
    if (set.empty() && o.elasticPenalty > 0) {
      ++st.unmetRows;
      continue;
    }
    if (set.empty()) {
      finish(IlpStatus::EmptyCell);
      return {};
    }
    if (seen.insert(set).second) atLeastOne.push_back(set);
  }

  if (o.dropImpliedRows) {
    dropImplied(atMostOne, true, int(c.pts.size()));
    dropImplied(atLeastOne, false, int(c.pts.size()));
  }

  // The ILP (Eq. 5-9) in GLPK: binary o_i, maximize sum score(i) o_i (Eq. 6).
  glp_term_out(GLP_OFF);
  glp_prob* lp = glp_create_prob();
  glp_set_obj_dir(lp, GLP_MAX);
  const int n = int(c.pts.size());
  // Elastic rows: each "at least one" row of Eq. 7-8 gets a slack in [0, 1] that costs
  // elasticPenalty, more than any point scores, so rows go unmet only where no grid meets them.
  const int slacks = o.elasticPenalty > 0 ? int(atLeastOne.size()) : 0;
  glp_add_cols(lp, n + slacks);
  for (int j = 0; j < n; ++j) {
    glp_set_col_kind(lp, j + 1, GLP_BV);
    glp_set_obj_coef(lp, j + 1, c.score[j]);
  }
  for (int k = 0; k < slacks; ++k) {
    glp_set_col_bnds(lp, n + k + 1, GLP_DB, 0.0, 1.0);
    glp_set_obj_coef(lp, n + k + 1, -o.elasticPenalty);
  }
  const int m = int(atMostOne.size() + atLeastOne.size()) + 1;
  glp_add_rows(lp, m);
  std::vector<int> ia{0}, ja{0};
  std::vector<double> ar{0.0};
  int row = 0;
  auto addRow = [&](const std::vector<int>& vars, int type, double lo, double hi) {
    ++row;
    glp_set_row_bnds(lp, row, type, lo, hi);
    for (int v : vars) ia.push_back(row), ja.push_back(v + 1), ar.push_back(1.0);
  };
  for (const auto& s : atMostOne) addRow(s, GLP_UP, 0, 1);
  for (size_t k = 0; k < atLeastOne.size(); ++k) {
    addRow(atLeastOne[k], GLP_LO, 1, 0);
    if (slacks) ia.push_back(row), ja.push_back(n + int(k) + 1), ar.push_back(1.0);
  }
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  addRow(all, GLP_FX, count, count);  // Eq. 9
  glp_load_matrix(lp, int(ia.size()) - 1, ia.data(), ja.data(), ar.data());
  st.constraints = m;
  st.nonzeros = int(ia.size()) - 1;

  // An interrupt ends the search from GLPK's callback, which branch-and-bound calls at every
  // node; the question itself is asked at most every 50 ms.
  struct Stop {
    const std::function<bool()>* keepGoing;
    Clock::time_point last;
    bool stopped = false;
  } stop{&o.keepGoing, Clock::now() - std::chrono::hours(1)};
  glp_iocp parm;
  glp_init_iocp(&parm);
  if (o.keepGoing) {
    parm.cb_func = [](glp_tree* tree, void* info) {
      Stop& s = *static_cast<Stop*>(info);
      const auto now = Clock::now();
      if (!s.stopped && now - s.last >= std::chrono::milliseconds(50)) {
        s.last = now;
        s.stopped = !(*s.keepGoing)();
      }
      if (s.stopped) glp_ios_terminate(tree);
    };
    parm.cb_info = &stop;
  }
  parm.msg_lev = GLP_MSG_OFF;
  parm.presolve = GLP_ON;
  parm.mip_gap = o.mipGap;
  parm.tm_lim = int(std::min(1e9, o.timeLimitS * 1000));
  parm.fp_heur = GLP_ON;
  parm.clq_cuts = GLP_ON;
  const int ret = glp_intopt(lp, &parm);
  const int status = glp_mip_status(lp);
  std::vector<cv::Point> selected;
  if (status == GLP_OPT || status == GLP_FEAS) {
    for (int j = 0; j < n; ++j)
      if (glp_mip_col_val(lp, j + 1) > 0.5) selected.push_back(c.pts[j]);
    st.objective = glp_mip_obj_val(lp);
    for (int k = 0; k < slacks; ++k) {
      const double v = glp_mip_col_val(lp, n + k + 1);
      st.unmetRows += v > 0.5;
      st.objective += o.elasticPenalty * v;  // the points' likelihood alone
    }
  }
  glp_delete_prob(lp);
  if (stop.stopped || ret == GLP_ESTOP) throw Cancelled{};
  if (status == GLP_OPT && ret == 0)
    finish(IlpStatus::Optimal);
  else if ((status == GLP_FEAS || status == GLP_OPT) && ret == GLP_EMIPGAP)
    finish(IlpStatus::FeasibleGap);
  else if (status == GLP_FEAS || status == GLP_OPT)
    finish(IlpStatus::FeasibleTimeLimit);
  else if (ret == GLP_ETMLIM)
    finish(IlpStatus::NoSolutionTimeLimit);
  else
    finish(IlpStatus::Infeasible);
  return selected;
}

StripCount countAlongStrip(const cv::Mat& score, const cv::Rect& valid, int axis, int from, int to, double extent,
                           int nMin, int nMax, const GridOptions& o) {
  const auto t0 = Clock::now();
  // Along x for a horizontal strip; a vertical strip is the same problem on the transpose.
  cv::Mat s = score;
  cv::Rect v = valid;
  if (axis == 1) {
    cv::transpose(score, s);
    v = cv::Rect(valid.y, valid.x, valid.height, valid.width);
  }
  from = std::max(from, v.y), to = std::min(to, v.br().y);
  StripCount result;
  if (to <= from) return result;
  // The strip's best pixel at each position along it: one row of candidates.
  cv::Mat line;
  cv::reduce(s.rowRange(from, to), line, 0, cv::REDUCE_MAX);
  StitchExtent e{extent, 1, o.stripTolerance, 0};
  const cv::Rect lineValid(v.x, 0, v.width, 1);
  for (int n = std::max(1, nMin); n <= nMax; ++n) {
    if (o.keepGoing && !o.keepGoing()) throw Cancelled{};
    IlpStats st;
    const std::vector<cv::Point> pts = selectPoints(line, lineValid, e, {}, n, o, &st);
    if (!st.solved()) continue;
    StripSolution sol{n, st.objective / n, {}};
    for (const auto& p : pts) sol.positions.push_back(p.x);
    std::sort(sol.positions.begin(), sol.positions.end());
    if (sol.positions.size() > 1) {
      double gap = 0;
      for (size_t i = 1; i < sol.positions.size(); ++i)
        gap += line.at<float>(0, int(std::lround(0.5 * (sol.positions[i - 1] + sol.positions[i]))));
      sol.gapLevel = gap / double(sol.positions.size() - 1);
    }
    result.solutions.push_back(std::move(sol));
  }
  result.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return result;
}

const StripSolution* StripCount::best() const {
  const StripSolution* b = nullptr;
  for (const auto& s : solutions)
    if (!b || s.normalizedObjective > b->normalizedObjective) b = &s;
  return b;
}

const StripSolution* StripCount::find(int n) const {
  for (const auto& s : solutions)
    if (s.count == n) return &s;
  return nullptr;
}

std::vector<std::pair<int, double>> rankStripCounts(const std::vector<StripCount>& strips, bool mean, const StripCount*& winner) {
  std::map<int, std::pair<double, size_t>> byCount;  // count -> (objective, strips)
  for (const auto& s : strips)
    for (const auto& sol : s.solutions) {
      auto& [v, n] = byCount[sol.count];
      v = mean ? v + sol.normalizedObjective : std::max(n ? v : -1e300, sol.normalizedObjective);
      ++n;
    }
  size_t most = 0;
  for (const auto& [c, vn] : byCount) most = std::max(most, vn.second);
  std::vector<std::pair<int, double>> out;
  for (const auto& [c, vn] : byCount)
    if (!mean || vn.second == most) out.emplace_back(c, mean ? vn.first / double(vn.second) : vn.first);
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  winner = nullptr;
  const StripSolution* best = nullptr;
  if (!out.empty())
    for (const auto& s : strips)
      if (const StripSolution* a = s.find(out[0].first); a && (!best || a->normalizedObjective > best->normalizedObjective))
        best = a, winner = &s;
  return out;
}

std::vector<std::pair<int, double>> chooseStripCount(std::vector<std::pair<int, double>> ranked, const std::vector<StripCount>& strips,
                                                     double latticePitch, bool mean, CountChoice* choice) {
  CountChoice c;
  c.latticePitch = std::max(0.0, latticePitch);
  // The mean span over the strips that reached count n (0 where none has two points).
  auto span = [&](int n) {
    double sum = 0;
    int k = 0;
    for (const auto& s : strips)
      if (const StripSolution* a = s.find(n); a && a->positions.size() > 1) sum += a->positions.back() - a->positions.front(), ++k;
    return k ? sum / k : 0.0;
  };
  if (c.latticePitch > 0) {
    std::vector<std::pair<int, double>> on, off;
    for (const auto& rc : ranked) {
      const double s = span(rc.first);
      const bool onLattice = rc.first < 2 || (s > 0 && std::abs(s / c.latticePitch - (rc.first - 1)) <= 0.5);
      (onLattice ? on : off).push_back(rc);
      if (!onLattice) c.offLattice.push_back(rc.first);
    }
    // Where no count is on the lattice, its step says nothing about these strips.
    if (!on.empty()) {
      ranked = on;
      ranked.insert(ranked.end(), off.begin(), off.end());
    } else {
      c.offLattice.clear();
    }
  }
  auto isOff = [&](int n) { return std::find(c.offLattice.begin(), c.offLattice.end(), n) != c.offLattice.end(); };
  while (!ranked.empty()) {
    const int n = ranked[0].first;
    const auto next = std::find_if(ranked.begin(), ranked.end(), [&](const auto& rc) { return rc.first == n + 1; });
    if (next == ranked.end() || isOff(n + 1)) break;
    // Likelihood of the added point, the stitch level and the gap level at n.
    double gain = 0, level = 0, gapLevel = 0, bestAtN = -1e300;
    int k = 0;
    for (const auto& s : strips) {
      const StripSolution *a = s.find(n), *b = s.find(n + 1);
      if (!a || !b || !std::isfinite(a->gapLevel)) continue;
      const double g = (n + 1) * b->normalizedObjective - n * a->normalizedObjective;
      if (mean) {
        gain += g, level += a->normalizedObjective, gapLevel += a->gapLevel, ++k;
      } else if (a->normalizedObjective > bestAtN) {
        bestAtN = a->normalizedObjective;
        gain = g, level = a->normalizedObjective, gapLevel = a->gapLevel, k = 1;
      }
    }
    if (mean && k) gain /= k, level /= k, gapLevel /= k;
    if (!k || gain < 0.5 * (level + gapLevel)) break;
    std::rotate(ranked.begin(), next, next + 1);
    ++c.edgeStitches;
  }
  if (choice) *choice = c;
  return ranked;
}

namespace {

// The label and score maps' values at the pixel nearest centre i of the grid (clamped to the map).
void readCentre(StitchGrid& g, size_t i, const cv::Mat& label, const cv::Mat& score) {
  const int x = std::clamp(int(std::lround(g.centers[i].x)), 0, label.cols - 1);
  const int y = std::clamp(int(std::lround(g.centers[i].y)), 0, label.rows - 1);
  g.labels[i] = label.at<uint8_t>(y, x);
  g.scores[i] = score.at<float>(y, x);
}

}  // namespace

StitchGrid sortIntoGrid(const std::vector<cv::Point2f>& points, int rows, int cols, const cv::Mat& label,
                        const cv::Mat& score) {
  StitchGrid g;
  g.rows = rows, g.cols = cols;
  std::vector<cv::Point2f> p = points;
  // Bottom row first: larger image y first.
  std::sort(p.begin(), p.end(), [](const cv::Point2f& a, const cv::Point2f& b) { return a.y > b.y; });
  for (int r = 0; r < rows; ++r)
    std::sort(p.begin() + size_t(r) * cols, p.begin() + size_t(r + 1) * cols,
              [](const cv::Point2f& a, const cv::Point2f& b) { return a.x < b.x; });
  g.centers = p;
  g.labels.resize(p.size());
  g.scores.resize(p.size());
  for (size_t i = 0; i < p.size(); ++i) readCentre(g, i, label, score);
  return g;
}

int extendGridEdges(StitchGrid& g, const cv::Mat& evidence, const cv::Mat& label, const cv::Mat& score, const cv::Rect& valid,
                    double radius, int added[4]) {
  for (int k = 0; k < 4; ++k) added[k] = 0;
  if (g.rows < 2 || g.cols < 2 || int(g.centers.size()) != g.rows * g.cols || g.extent.w <= 0 || g.extent.h <= 0) return 0;
  const int rx = std::max(1, int(std::lround(radius * g.extent.w))), ry = std::max(1, int(std::lround(radius * g.extent.h)));
  const cv::Rect image(0, 0, evidence.cols, evidence.rows);
  // The largest evidence within the box around p, and where it is.
  auto boxAround = [&](const cv::Point2f& p) {
    return cv::Rect(int(std::lround(p.x)) - rx, int(std::lround(p.y)) - ry, 2 * rx + 1, 2 * ry + 1);
  };
  auto boxMax = [&](const cv::Point2f& p, cv::Point2f* at = nullptr, const cv::Rect& within = cv::Rect()) {
    const cv::Rect box = boxAround(p) & (within.area() > 0 ? within & image : image);
    if (box.area() == 0) return 0.0;
    double hi = 0;
    cv::Point loc;
    cv::minMaxLoc(evidence(box), nullptr, &hi, nullptr, &loc);
    if (at) *at = cv::Point2f(float(box.x + loc.x), float(box.y + loc.y));
    return hi;
  };
  // The grid as rows of points, row 0 the bottom one.
  std::vector<std::vector<cv::Point2f>> m(size_t(g.rows));
  for (int r = 0; r < g.rows; ++r) m[size_t(r)].assign(g.centers.begin() + long(r) * g.cols, g.centers.begin() + long(r + 1) * g.cols);
  int total = 0;
  for (bool grew = true; grew;) {
    grew = false;
    for (int side = 0; side < 4; ++side) {
      const int R = int(m.size()), C = int(m[0].size());
      const bool alongRows = side < 2;  // a row below (0) or above (1); a column left (2) or right (3)
      const int n = alongRows ? C : R;
      auto at = [&](int line, int i) -> cv::Point2f& { return alongRows ? m[size_t(line)][size_t(i)] : m[size_t(i)][size_t(line)]; };
      const int lines = alongRows ? R : C;
      const bool far = side == 1 || side == 3;
      const int last = far ? lines - 1 : 0, dir = far ? -1 : 1, k = std::min(2, lines - 1);
      std::vector<cv::Point2f> predicted(static_cast<size_t>(n));
      bool inside = true;
      for (int i = 0; i < n && inside; ++i) {
        const cv::Point2f step = (at(last, i) - at(last + dir * k, i)) * (1.0f / float(k));
        predicted[size_t(i)] = at(last, i) + step;
        inside = (boxAround(predicted[size_t(i)]) & valid).area() > 0;
      }
      if (!inside) continue;
      double S = 0, G = 0, L = 0;
      int nG = 0;
      for (int line = 0; line < lines; ++line)
        for (int i = 0; i < n; ++i) {
          S += boxMax(at(line, i));
          if (line + 1 < lines) G += boxMax(0.5f * (at(line, i) + at(line + 1, i))), ++nG;
        }
      S /= double(lines) * n;
      G /= nG;
      std::vector<cv::Point2f> found(static_cast<size_t>(n));
      for (int i = 0; i < n; ++i) L += boxMax(predicted[size_t(i)], &found[size_t(i)], valid);
      L /= n;
      if (!(S > G) || L <= 0.5 * (S + G)) continue;
      if (alongRows) {
        m.insert(far ? m.end() : m.begin(), found);
      } else {
        for (int r = 0; r < R; ++r) m[size_t(r)].insert(far ? m[size_t(r)].end() : m[size_t(r)].begin(), found[size_t(r)]);
      }
      ++added[side];
      total += n;
      grew = true;
    }
  }
  if (total == 0) return 0;
  std::vector<cv::Point2f> pts;
  for (const auto& row : m) pts.insert(pts.end(), row.begin(), row.end());
  g.rows = int(m.size()), g.cols = int(m[0].size());
  g.centers = pts;
  g.labels.resize(pts.size());
  g.scores.resize(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) readCentre(g, i, label, score);
  return total;
}

int regularizeGrid(StitchGrid& g, const cv::Mat& label, const cv::Mat& score, double tolerance) {
  const int n = g.rows * g.cols;
  if (n < 6 || int(g.centers.size()) != n || g.extent.w <= 0 || g.extent.h <= 0) return 0;
  // Basis 1, c, r, c^2, c r, r^2 with c, r scaled to [-1, 1]; SVD solves a degenerate one (a
  // single row or column) in the least-norm sense.
  auto basis = [&](int i, double* f) {
    const double c = g.cols > 1 ? 2.0 * (i % g.cols) / (g.cols - 1) - 1 : 0, r = g.rows > 1 ? 2.0 * (i / g.cols) / (g.rows - 1) - 1 : 0;
    f[0] = 1, f[1] = c, f[2] = r, f[3] = c * c, f[4] = c * r, f[5] = r * r;
  };
  cv::Mat A(n, 6, CV_64F), bx(n, 1, CV_64F), by(n, 1, CV_64F);
  for (int i = 0; i < n; ++i) {
    basis(i, A.ptr<double>(i));
    bx.at<double>(i) = g.centers[i].x, by.at<double>(i) = g.centers[i].y;
  }
  std::vector<double> w(n, 1.0), err(n, 0.0);
  cv::Mat cx, cy;
  for (int it = 0; it < 12; ++it) {
    cv::Mat Aw = A.clone(), bxw = bx.clone(), byw = by.clone();
    for (int i = 0; i < n; ++i) {
      const double s = std::sqrt(w[i]);
      Aw.row(i) *= s, bxw.at<double>(i) *= s, byw.at<double>(i) *= s;
    }
    cv::solve(Aw, bxw, cx, cv::DECOMP_SVD);
    cv::solve(Aw, byw, cy, cv::DECOMP_SVD);
    for (int i = 0; i < n; ++i) {
      const double ex = (A.row(i).dot(cx.t()) - g.centers[i].x) / g.extent.w, ey = (A.row(i).dot(cy.t()) - g.centers[i].y) / g.extent.h;
      err[i] = std::hypot(ex, ey);
      // Tukey's biweight, cut off at half a stitch; the first pass is plain least squares.
      const double t = err[i] / 0.5;
      w[i] = t < 1 ? (1 - t * t) * (1 - t * t) : 0.0;
    }
  }
  int moved = 0;
  for (int i = 0; i < n; ++i) {
    if (err[i] <= tolerance) continue;
    g.centers[i] = cv::Point2f(float(A.row(i).dot(cx.t())), float(A.row(i).dot(cy.t())));
    readCentre(g, size_t(i), label, score);
    ++moved;
  }
  return moved;
}

std::vector<cv::Rect> readWindows(const StitchGrid& g, const cv::Size& maps, double window) {
  const cv::Rect image(0, 0, maps.width, maps.height);
  const int rx = std::max(0, int(std::lround(window * g.extent.w))), ry = std::max(0, int(std::lround(window * g.extent.h)));
  std::vector<cv::Rect> out;
  out.reserve(g.centers.size());
  for (const cv::Point2f& c : g.centers) {
    const int x = std::clamp(int(std::lround(c.x)), 0, image.width - 1);
    const int y = std::clamp(int(std::lround(c.y)), 0, image.height - 1);
    out.push_back(cv::Rect(x - rx, y - ry, 2 * rx + 1, 2 * ry + 1) & image);
  }
  return out;
}

void readStitchTypes(StitchGrid& g, const std::vector<cv::Mat>& maps, double window) {
  CV_Assert(!maps.empty());
  const size_t types = maps.size();
  const std::vector<cv::Rect> windows = readWindows(g, maps[0].size(), window);
  g.labels.resize(g.centers.size());
  g.scores.resize(g.centers.size());
  for (size_t k = 0; k < g.centers.size(); ++k) {
    const cv::Rect& win = windows[k];
    for (size_t t = 0; t < types; ++t) {
      const float v = float(cv::mean(maps[t](win))[0]);
      if (t == 0 || v > g.scores[k]) g.scores[k] = v, g.labels[k] = int(t);
    }
  }
}

std::vector<float> typeMargins(const StitchGrid& g, const std::vector<cv::Mat>& maps, double window) {
  CV_Assert(!maps.empty() && g.labels.size() == g.centers.size());
  const std::vector<cv::Rect> windows = readWindows(g, maps[0].size(), window);
  std::vector<float> out(g.centers.size(), 0.0f);
  for (size_t k = 0; k < g.centers.size(); ++k) {
    const cv::Rect& win = windows[k];
    double own = 0, other = -1e30;
    for (size_t t = 0; t < maps.size(); ++t) {
      const double v = cv::mean(maps[t](win))[0];
      if (int(t) == g.labels[k]) own = v;
      else other = std::max(other, v);
    }
    out[k] = maps.size() < 2 ? 1.0f : float(std::max(0.0, own - other));
  }
  return out;
}

std::vector<cv::Point2f> greedyCenters(const cv::Mat& score, const StitchExtent& e, double threshold) {
  cv::Mat s = score.clone();
  const int wx = std::max(1, int(std::floor(e.wMin()))), wy = std::max(1, int(std::floor(e.hMin())));
  std::vector<cv::Point2f> out;
  for (;;) {
    double mx;
    cv::Point at;
    cv::minMaxLoc(s, nullptr, &mx, nullptr, &at);
    if (mx < threshold) break;
    out.emplace_back(float(at.x), float(at.y));
    // No other centre closer than the minimum stitch extent.
    const cv::Rect r = cv::Rect(at.x - wx + 1, at.y - wy + 1, 2 * wx - 1, 2 * wy - 1) & cv::Rect(0, 0, s.cols, s.rows);
    s(r).setTo(cv::Scalar(0));
  }
  return out;
}

}  // namespace knit
