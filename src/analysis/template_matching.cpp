#include "analysis/template_matching.h"

#include "core/threads.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

#include "core/progress.h"

namespace knit {

MatchMethod matchMethodFromName(const std::string& name) {
  if (name == "bbsg") return MatchMethod::BBSg;
  if (name == "bbs") return MatchMethod::BBS;
  if (name == "ncc") return MatchMethod::NCC;
  if (name == "sad") return MatchMethod::SAD;
  throw std::invalid_argument("unknown matching method '" + name + "' (expected bbsg, bbs, ncc or sad)");
}

const char* matchMethodName(MatchMethod m) {
  switch (m) {
    case MatchMethod::BBSg: return "bbsg";
    case MatchMethod::BBS: return "bbs";
    case MatchMethod::NCC: return "ncc";
    case MatchMethod::SAD: return "sad";
  }
  return "?";
}

namespace {

int threadCount(int requested) {
  if (requested > 0) return requested;
  return std::max(1u, std::thread::hardware_concurrency());
}

/// Asks MatchOptions::progress whether to go on: from any thread, one at a time (a thread that
/// finds another asking goes on), each thread at most every 50 ms. Once told to stop, every
/// later ask says stop; finish() then throws knit::Cancelled.
class StopPoll {
 public:
  explicit StopPoll(const std::function<bool(double)>& progress) : progress_(progress) {}
  /// `last`: the calling thread's time of its last ask.
  bool goOn(double fraction, std::chrono::steady_clock::time_point& last) {
    if (stop_.load(std::memory_order_relaxed)) return false;
    if (!progress_) return true;
    const auto now = std::chrono::steady_clock::now();
    if (now - last < std::chrono::milliseconds(50)) return true;
    last = now;
    std::unique_lock<std::mutex> lock(m_, std::try_to_lock);
    if (!lock.owns_lock()) return true;
    if (stop_) return false;  // told by another thread while this one waited
    if (!progress_(std::clamp(fraction, 0.0, 1.0))) stop_ = true;
    return !stop_;
  }
  bool stopped() const { return stop_; }
  void finish() const {
    if (stop_) throw Cancelled{};
  }

 private:
  const std::function<bool(double)>& progress_;
  std::mutex m_;
  std::atomic<bool> stop_{false};
};

/// Runs body(begin, end) over [0, n) split into contiguous chunks, one per thread.
template <class F>
void parallelFor(int n, int threads, F&& body) {
  threads = std::max(1, std::min(threads, n));
  if (threads == 1) return body(0, n);
  auto chunk = [&](int t) { body(int(int64_t(n) * t / threads), int(int64_t(n) * (t + 1) / threads)); };
  std::vector<std::thread> pool = startThreads(threads, chunk);
  // The chunks of threads the system would not start run here.
  for (int t = int(pool.size()); t < threads; ++t) chunk(t);
  for (auto& th : pool) th.join();
}

/// Window centres on a grid of `step`-pixel steps, values `grid` (rows: y), spread over the
/// image by bilinear interpolation; 0 outside the centres' hull.
cv::Mat spreadGrid(const cv::Mat& grid, int step, int cx0, int cy0, cv::Size size) {
  cv::Mat out(size, CV_32F, cv::Scalar(0));
  const int gx = grid.cols, gy = grid.rows;
  for (int y = cy0; y <= cy0 + (gy - 1) * step && y < size.height; ++y) {
    const float fy = float(y - cy0) / step;
    const int y0 = std::min(int(fy), gy - 1), y1 = std::min(y0 + 1, gy - 1);
    const float ty = fy - y0;
    float* o = out.ptr<float>(y);
    for (int x = cx0; x <= cx0 + (gx - 1) * step && x < size.width; ++x) {
      const float fx = float(x - cx0) / step;
      const int x0 = std::min(int(fx), gx - 1), x1 = std::min(x0 + 1, gx - 1);
      const float tx = fx - x0;
      o[x] = (1 - ty) * ((1 - tx) * grid.at<float>(y0, x0) + tx * grid.at<float>(y0, x1)) +
             ty * ((1 - tx) * grid.at<float>(y1, x0) + tx * grid.at<float>(y1, x1));
    }
  }
  return out;
}

/// Features of the distinct k x k patches of `img` (rows: patches in row-major order of the
/// patch grid): the RGB values and, for BBSg, sqrt(lambda_G) times the grey-level gradient
/// (Sobel / 8, per pixel), each weighted by a Gaussian over the patch (sigma 0.6 px, weights
/// summing to 1, as Dekel et al.'s implementation).
cv::Mat patchFeatures(const cv::Mat& img, const cv::Mat& gx, const cv::Mat& gy, int k, bool gradient,
                      float lambdaG) {
  const int px = img.cols / k, py = img.rows / k;
  const int dim = k * k * (gradient ? 5 : 3);
  std::vector<float> w(size_t(k) * k);
  double sum = 0;
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < k; ++i) {
      const double dx = i - (k - 1) / 2.0, dy = j - (k - 1) / 2.0;
      sum += w[size_t(j) * k + i] = float(std::exp(-(dx * dx + dy * dy) / (2 * 0.6 * 0.6)));
    }
  for (auto& v : w) v = float(v / sum);
  const float sg = std::sqrt(lambdaG);
  cv::Mat f(px * py, dim, CV_32F);
  for (int v = 0; v < py; ++v)
    for (int u = 0; u < px; ++u) {
      float* o = f.ptr<float>(v * px + u);
      for (int j = 0; j < k; ++j)
        for (int i = 0; i < k; ++i) {
          const float wi = w[size_t(j) * k + i];
          const cv::Vec3f c = img.at<cv::Vec3f>(v * k + j, u * k + i);
          *o++ = wi * c[0];
          *o++ = wi * c[1];
          *o++ = wi * c[2];
          if (gradient) {
            *o++ = sg * wi * gx.at<float>(v * k + j, u * k + i);
            *o++ = sg * wi * gy.at<float>(v * k + j, u * k + i);
          }
        }
    }
  return f;
}

/// Squared Euclidean distances between the rows of A and of B: |a|^2 + |b|^2 - 2 a.b; with a
/// poll, in blocks of rows between which it is asked whether to go on (`share`: the part of
/// the whole map this is).
cv::Mat squaredDistances(const cv::Mat& A, const cv::Mat& B, StopPoll* poll = nullptr, double share = 0) {
  cv::Mat d(A.rows, B.rows, CV_32F);
  const int block = poll ? 4096 : std::max(1, A.rows);
  auto last = std::chrono::steady_clock::now() - std::chrono::hours(1);
  for (int r0 = 0; r0 < A.rows; r0 += block) {
    if (poll && !poll->goOn(share * r0 / A.rows, last)) return d;
    const int r1 = std::min(A.rows, r0 + block);
    cv::Mat part = d.rowRange(r0, r1);
    cv::gemm(A.rowRange(r0, r1), B, -2.0, cv::noArray(), 0, part, cv::GEMM_2_T);
  }
  cv::Mat a2, b2;
  cv::reduce(A.mul(A), a2, 1, cv::REDUCE_SUM);
  cv::reduce(B.mul(B), b2, 1, cv::REDUCE_SUM);
  for (int i = 0; i < d.rows; ++i) {
    float* r = d.ptr<float>(i);
    const float ai = a2.at<float>(i);
    for (int j = 0; j < d.cols; ++j) r[j] = std::max(0.f, r[j] + ai + b2.at<float>(j));
  }
  return d;
}

/// Best-buddy pairs of one window (Eq. 2-3). rows[p] points at the cached appearance distances
/// of window patch p to every template patch q (M floats), L is the position term
/// lambda_L |x_p - x_q|^2 (N x M), the same for every window. Scratch holds 3 M floats.
__attribute__((target_clones("avx2", "default")))
int countBestBuddies(const float* const* rows, const float* L, int N, int M, float* scratch, int* colArg,
                     int* rowArg) {
  float* colMin = scratch;
  float* d = scratch + M;
  for (int q = 0; q < M; ++q) colMin[q] = std::numeric_limits<float>::max();
  for (int p = 0; p < N; ++p) {
    const float* a = rows[p];
    const float* l = L + size_t(p) * M;
    float best = std::numeric_limits<float>::max();
    for (int q = 0; q < M; ++q) {
      const float v = a[q] + l[q];
      d[q] = v;
      best = std::min(best, v);
      const bool better = v < colMin[q];
      colMin[q] = better ? v : colMin[q];
      colArg[q] = better ? p : colArg[q];
    }
    int arg = 0;
    while (d[arg] != best) ++arg;
    rowArg[p] = arg;
  }
  int count = 0;
  for (int p = 0; p < N; ++p) count += colArg[rowArg[p]] == p;
  return count;
}

cv::Mat bbsMap(const cv::Mat& image, const cv::Rect& templ, const MatchOptions& o) {
  const int k = o.patchSize;
  const bool grad = o.method == MatchMethod::BBSg;
  cv::Mat smooth, gray, gx, gy;
  if (o.blurSigma > 0)
    cv::GaussianBlur(image, smooth, cv::Size(0, 0), o.blurSigma);
  else
    smooth = image;
  cv::cvtColor(smooth, gray, cv::COLOR_BGR2GRAY);
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3, 1.0 / 8);
  const int npx = image.cols / k, npy = image.rows / k;
  const int tpx = templ.width / k, tpy = templ.height / k;
  const cv::Rect roi(0, 0, npx * k, npy * k);
  const cv::Mat imgF = patchFeatures(smooth(roi), gx(roi), gy(roi), k, grad, o.lambdaG);
  const cv::Rect t(templ.x, templ.y, tpx * k, tpy * k);
  const cv::Mat tplF = patchFeatures(smooth(t), gx(t), gy(t), k, grad, o.lambdaG);
  const int M = tplF.rows, N = M;
  // Caching (Dekel et al. 2015, Sec. 4): the appearance distance of an image patch to each
  // template patch is computed once and shared by every window that contains the patch; the
  // position term depends only on the patches' places in window and template.
  StopPoll poll(o.progress);
  const cv::Mat A = squaredDistances(imgF, tplF, &poll, 0.2);  // (npx * npy) x M
  poll.finish();
  // Positions in pixels / 256, as Dekel et al.'s implementation scales them against RGB in [0, 1].
  std::vector<float> L(size_t(N) * M);
  for (int p = 0; p < N; ++p)
    for (int q = 0; q < M; ++q) {
      const float dx = float((p % tpx - q % tpx) * k) / 256.f, dy = float((p / tpx - q / tpx) * k) / 256.f;
      L[size_t(p) * M + q] = o.lambdaL * (dx * dx + dy * dy);
    }
  const int nwx = npx - tpx + 1, nwy = npy - tpy + 1;
  cv::Mat grid(nwy, nwx, CV_32F);
  std::atomic<int> rowsDone{0};
  parallelFor(nwy, threadCount(o.threads), [&](int v0, int v1) {
    std::vector<const float*> rows(N);
    std::vector<float> scratch(3 * size_t(M));
    std::vector<int> colArg(M), rowArg(N);
    auto last = std::chrono::steady_clock::now() - std::chrono::hours(1);
    for (int v = v0; v < v1; ++v, ++rowsDone)
      for (int u = 0; u < nwx; ++u) {
        // A window of a large template takes a millisecond or more: ask between windows.
        if (!poll.goOn(0.2 + 0.8 * (rowsDone + double(u) / nwx) / nwy, last)) return;
        for (int p = 0; p < N; ++p) rows[p] = A.ptr<float>((v + p / tpx) * npx + u + p % tpx);
        grid.at<float>(v, u) =
            float(countBestBuddies(rows.data(), L.data(), N, M, scratch.data(), colArg.data(), rowArg.data())) /
            float(std::min(N, M));
      }
  });
  poll.finish();
  return spreadGrid(grid, k, t.width / 2, t.height / 2, image.size());
}

cv::Mat sadMap(const cv::Mat& image, const cv::Rect& templ, const MatchOptions& o) {
  const int k = o.patchSize;
  const cv::Rect t(templ.x, templ.y, templ.width / k * k, templ.height / k * k);
  const cv::Mat tpl = image(t).clone();
  const int nwx = (image.cols - t.width) / k + 1, nwy = (image.rows - t.height) / k + 1;
  cv::Mat grid(nwy, nwx, CV_32F);
  StopPoll poll(o.progress);
  std::atomic<int> rowsDone{0};
  parallelFor(nwy, threadCount(o.threads), [&](int v0, int v1) {
    auto last = std::chrono::steady_clock::now() - std::chrono::hours(1);
    for (int v = v0; v < v1; ++v, ++rowsDone)
      for (int u = 0; u < nwx; ++u) {
        if (!poll.goOn((rowsDone + double(u) / nwx) / nwy, last)) return;
        double sum = 0;
        for (int y = 0; y < t.height; ++y) {
          const float* a = image.ptr<float>(v * k + y) + 3 * u * k;
          const float* b = tpl.ptr<float>(y);
          float s = 0;
          for (int x = 0; x < 3 * t.width; ++x) s += std::abs(a[x] - b[x]);
          sum += s;
        }
        grid.at<float>(v, u) = float(1.0 - sum / (3.0 * t.width * t.height));
      }
  });
  poll.finish();
  return spreadGrid(grid, k, t.width / 2, t.height / 2, image.size());
}

cv::Mat nccMap(const cv::Mat& image, const cv::Rect& templ) {
  cv::Mat r;
  cv::matchTemplate(image, image(templ), r, cv::TM_CCOEFF_NORMED);
  cv::Mat out(image.size(), CV_32F, cv::Scalar(0));
  cv::Mat clamped = cv::max(r, 0.0);
  cv::patchNaNs(clamped, 0);
  clamped.copyTo(out(cv::Rect(templ.width / 2, templ.height / 2, r.cols, r.rows)));
  return out;
}

}  // namespace

double bestBuddiesSimilarity(const cv::Mat& P, const cv::Mat& Q) {
  CV_Assert(P.type() == CV_32F && Q.type() == CV_32F && P.cols == Q.cols);
  const cv::Mat D = squaredDistances(P, Q);
  std::vector<int> nnP(P.rows), nnQ(Q.rows);
  for (int i = 0; i < P.rows; ++i) {
    cv::Point m;
    cv::minMaxLoc(D.row(i), nullptr, nullptr, &m, nullptr);
    nnP[i] = m.x;
  }
  for (int j = 0; j < Q.rows; ++j) {
    cv::Point m;
    cv::minMaxLoc(D.col(j), nullptr, nullptr, &m, nullptr);
    nnQ[j] = m.y;
  }
  int count = 0;
  for (int i = 0; i < P.rows; ++i) count += nnQ[nnP[i]] == i;
  return double(count) / std::min(P.rows, Q.rows);
}

cv::Mat likelihoodMap(const cv::Mat& image, const cv::Rect& templ, const MatchOptions& o) {
  CV_Assert(image.type() == CV_32FC3);
  CV_Assert(o.patchSize >= 1);
  if ((templ & cv::Rect(0, 0, image.cols, image.rows)) != templ)
    throw std::invalid_argument("template rectangle outside the image");
  if (templ.width < 2 * o.patchSize || templ.height < 2 * o.patchSize)
    throw std::invalid_argument("template smaller than two patches in a direction");
  switch (o.method) {
    case MatchMethod::BBSg:
    case MatchMethod::BBS: return bbsMap(image, templ, o);
    case MatchMethod::SAD: return sadMap(image, templ, o);
    case MatchMethod::NCC: return nccMap(image, templ);
  }
  return {};
}

MergedLikelihood mergeLikelihoods(const std::vector<cv::Mat>& maps) {
  CV_Assert(!maps.empty());
  MergedLikelihood m{maps[0].clone(), cv::Mat(maps[0].size(), CV_8U, cv::Scalar(0))};
  for (size_t t = 1; t < maps.size(); ++t) {
    const cv::Mat better = maps[t] > m.score;
    maps[t].copyTo(m.score, better);
    m.label.setTo(cv::Scalar(double(t)), better);
  }
  return m;
}

}  // namespace knit
