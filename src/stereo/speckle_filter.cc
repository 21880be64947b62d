#include "speckle_filter.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "../core/vector_clones.h"

namespace pallet {
namespace detail {
namespace {

// One row of the speckle filter's input: 16 d rounded to the nearest (half to even), the 1/16 px
// that OpenCV's filterSpeckles and StereoBM compare in; 0 where invalid.
PALLET_VECTOR_CLONES
void QuantiseRow(const float* __restrict__ d, const uint8_t* __restrict__ v, int n,
                 int16_t* __restrict__ q) {
  for (int x = 0; x < n; ++x) {
    // Computed for every pixel and then chosen (so the loop vectorises); invalid ones are NaN.
    const float sixteenths = std::min(std::max(d[x] * 16.0f, -32768.0f), 32767.0f);
    const float chosen = v[x] ? sixteenths : 0.0f;
    q[x] = static_cast<int16_t>(static_cast<int32_t>(std::nearbyint(chosen)));
  }
}

// Which pixels of a row join their left neighbour (`left`) and the pixel above (`up`, none where
// q_up is null) in a speckle region: both valid, within `range` sixteenths. 1 or 0.
PALLET_VECTOR_CLONES
void SpeckleLinks(const int16_t* __restrict__ q, const uint8_t* __restrict__ v,
                  const int16_t* __restrict__ q_up, const uint8_t* __restrict__ v_up, int n,
                  int range, uint8_t* __restrict__ left, uint8_t* __restrict__ up) {
  left[0] = 0;
  for (int x = 1; x < n; ++x) {
    const int diff = q[x] - q[x - 1];
    left[x] =
        static_cast<uint8_t>((v[x] != 0) & (v[x - 1] != 0) & (diff <= range) & (diff >= -range));
  }
  if (!q_up) {
    std::fill(up, up + n, uint8_t{0});
    return;
  }
  for (int x = 0; x < n; ++x) {
    const int diff = q[x] - q_up[x];
    up[x] = static_cast<uint8_t>((v[x] != 0) & (v_up[x] != 0) & (diff <= range) & (diff >= -range));
  }
}

}  // namespace

// One pass with a union-find over provisional labels. The row loop is branch-free but for the
// rare join of two provisional labels; a label's parent is never above it, so one ascending pass
// finds every root.
void LabelSpeckles(const cv::Mat& disparity, const cv::Mat& valid, int max_pixels,
                   int range_sixteenths, cv::Mat* keep) {
  const int range = range_sixteenths;
  const int rows = disparity.rows, cols = disparity.cols;
  const size_t pixels = static_cast<size_t>(rows) * cols;
  // Not value-initialised (every entry is written before it is read): labels per pixel, and per
  // label its parent and pixel count (at most one label per pixel, and label 0: none).
  std::unique_ptr<int32_t[]> labels(new int32_t[pixels]), parents(new int32_t[pixels + 2]),
      counts(new int32_t[pixels + 2]);
  int32_t* __restrict__ parent = parents.get();
  int32_t* __restrict__ count = counts.get();
  std::vector<int16_t> quantised(2 * static_cast<size_t>(cols));
  std::vector<uint8_t> left_links(cols), up_links(cols);
  auto root = [parent](int32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  parent[0] = 0;
  count[0] = 0;
  int32_t next = 1;
  for (int y = 0; y < rows; ++y) {
    int16_t* q = &quantised[static_cast<size_t>(y % 2) * cols];
    const int16_t* q_up = y > 0 ? &quantised[static_cast<size_t>((y + 1) % 2) * cols] : nullptr;
    const uint8_t* v = valid.ptr<uint8_t>(y);
    QuantiseRow(disparity.ptr<float>(y), v, cols, q);
    SpeckleLinks(q, v, q_up, y > 0 ? valid.ptr<uint8_t>(y - 1) : nullptr, cols, range,
                 left_links.data(), up_links.data());
    int32_t* label_row = &labels[static_cast<size_t>(y) * cols];
    const int32_t* label_up = y > 0 ? label_row - cols : label_row;  // not read in row 0
    int32_t previous = 0;
    for (int x = 0; x < cols; ++x) {
      const int32_t a = previous & -static_cast<int32_t>(left_links[x]);
      const int32_t b = label_up[x] & -static_cast<int32_t>(up_links[x]);
      int32_t label = a | (b & -static_cast<int32_t>(a == 0));
      // Two provisional labels meet that may not be joined yet (one sum, so one branch).
      if (__builtin_expect((a != 0) + (b != 0) + (a != b) + (a != parent[b]) == 4, 0)) {
        const int32_t ra = root(a), rb = root(b);
        label = std::min(ra, rb);
        parent[std::max(ra, rb)] = label;
        parent[a] = parent[b] = label;
      }
      // A valid pixel joined to nothing opens a label (written ahead, taken or not).
      const int32_t fresh = -static_cast<int32_t>((label == 0) & (v[x] != 0));
      parent[next] = next;
      count[next] = 0;
      label |= next & fresh;
      next -= fresh;
      ++count[label];
      label_row[x] = label;
      previous = label;
    }
  }
  // Roots, region sizes, and what to keep (label 0, the invalid pixels, keeps what it has).
  for (int32_t l = 1; l < next; ++l) {
    parent[l] = parent[parent[l]];
    if (parent[l] != l) count[parent[l]] += count[l];
  }
  std::vector<uint8_t> kept(static_cast<size_t>(next));
  kept[0] = 255;
  for (int32_t l = 1; l < next; ++l) kept[l] = count[parent[l]] > max_pixels ? 255 : 0;
  for (int y = 0; y < rows; ++y) {
    const int32_t* label_row = &labels[static_cast<size_t>(y) * cols];
    uint8_t* k = keep->ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) k[x] = kept[label_row[x]];
  }
}

}  // namespace detail
}  // namespace pallet
