#include "texture.h"

#include <algorithm>
#include <cmath>

namespace pallet::synth {
namespace {

// A permutation of 0..255 (twice, to index without masking) and a value per entry: lattice noise
// by table look-up, periodic over 256 cells, with the seed shifting the lattice.
struct NoiseTable {
  NoiseTable() {
    for (int i = 0; i < 256; ++i) perm[i] = static_cast<uint8_t>(i);
    for (int i = 255; i > 0; --i)
      std::swap(perm[i], perm[Hash32(static_cast<uint32_t>(i)) % (i + 1)]);
    for (int i = 0; i < 256; ++i) {
      perm[256 + i] = perm[i];
      value[i] = HashUnit(static_cast<uint32_t>(i) + 0x51ed27U) * 2.0f - 1.0f;
    }
  }
  uint8_t perm[512];
  float value[256];
};

const NoiseTable& Table() {
  static const NoiseTable table;
  return table;
}

inline float Smooth(float t) { return t * t * (3.0f - 2.0f * t); }

// The weight of a noise of lattice spacing `lattice_m` sampled `footprint_m` apart (0: not
// filtered): value noise holds periods from about one lattice spacing up, and samples resolve
// periods of two spacings, so the noise is kept whole down to two footprints, faded out linearly
// to nothing at one. (Its mean, zero, stays; what the samples cannot resolve would alias, and
// differently in the two views.)
inline float Band(float lattice_m, float footprint_m) {
  if (footprint_m <= 0.0f) return 1.0f;
  return std::clamp(lattice_m / footprint_m - 1.0f, 0.0f, 1.0f);
}

// Value noise at `p` / `lattice_m` (metres), weighted by its Band; zero without computing it
// where the weight is.
inline float BandNoise(const Eigen::Vector3f& p, float lattice_m, float footprint_m,
                       uint32_t seed) {
  const float weight = Band(lattice_m, footprint_m);
  return weight > 0.0f ? weight * ValueNoise(p / lattice_m, seed) : 0.0f;
}

// Two octaves of value noise of lattice spacing `lattice_m` and 2.31 times finer, roughly in
// [-1, 1], band-limited for `footprint_m`.
inline float Fractal(const Eigen::Vector3f& p, float lattice_m, float footprint_m, uint32_t seed) {
  return 0.7f * BandNoise(p, lattice_m, footprint_m, seed) +
         0.3f * BandNoise(p + Eigen::Vector3f(5.1f, 1.7f, 3.3f) * (lattice_m / 2.31f),
                          lattice_m / 2.31f, footprint_m, seed + 1);
}

// The share of a footprint `h` wide (in the units of `a`) that lies where |a| < t: a thin line
// (|a| < t) filtered over the footprint, so that one thinner than the samples' spacing darkens
// them in proportion instead of hitting some and missing others.
inline float LineCoverage(float a, float t, float h) {
  a = std::abs(a);
  if (h <= 1e-6f) return a < t ? 1.0f : 0.0f;
  const float overlap = std::min(t, a + 0.5f * h) - std::max(-t, a - 0.5f * h);
  return std::clamp(overlap, 0.0f, h) / h;
}

float Wood(const Material& m, const Primitive& prim, const Eigen::Vector3f& local, float dirt,
           float footprint_m) {
  const int g = prim.grain_axis;
  const int a = (g + 1) % 3, b = (g + 2) % 3;
  const uint32_t s = prim.seed;
  // The tree's axis runs along the grain, off the board, different for every board.
  const float centre_a = (HashUnit(s * 3 + 1) - 0.5f) * 0.3f;
  const float centre_b = (HashUnit(s * 3 + 2) - 0.5f) * 0.3f + 0.12f;
  const float ring_spacing = 0.004f + 0.004f * HashUnit(s * 3 + 3);
  const float feature = static_cast<float>(m.feature_size_mm) * 1e-3f;
  // Fibres: stretched along the grain.
  // Fibres stretched along the grain, over a finer grain that keeps texture across it.
  Eigen::Vector3f q = (local + prim.texture_offset) / feature;
  const float fine = Band(feature / 1.7f, footprint_m) * ValueNoise(q * 1.7f, s + 3);
  q[g] *= 0.3f;
  const float fibre = 0.6f * Band(feature, footprint_m) * ValueNoise(q, s) + 0.4f * fine;
  // The rings wobble slowly along the grain.
  const float warp = 0.0015f * std::sin(local[g] * 23.0f + static_cast<float>(s & 1023));
  const float r = std::hypot(local[a] - centre_a, local[b] - centre_b) + warp;
  const float ring = 0.5f + 0.5f * std::sin(r * (6.2831853f / ring_spacing));
  const float board = 0.85f + 0.3f * HashUnit(s * 3 + 4);
  float albedo = static_cast<float>(m.albedo) * board * (1.0f - 0.18f * ring) *
                 (1.0f + static_cast<float>(m.texture_contrast) * fibre);
  if (dirt > 0.0f) {
    const float blotch = ValueNoise((local + prim.texture_offset) * 30.0f, s + 11);
    albedo *= 1.0f - dirt * std::clamp(blotch * 1.5f + 0.3f, 0.0f, 1.0f);
  }
  return albedo;
}

inline float SmoothStep(float edge0, float edge1, float x) {
  const float t = std::clamp((x - edge0) / (edge1 - edge0), 0.0f, 1.0f);
  return Smooth(t);
}

// The strokes of a 3 x 5 dot-matrix glyph cell (u, v in [0, 1)), the glyph chosen by `code`:
// stands in for the letters of the EPAL / EUR marks, which a stereo matcher sees as dark strokes.
bool GlyphStroke(uint32_t code, float u, float v) {
  const int column = std::clamp(static_cast<int>(u * 3.0f), 0, 2);
  const int row = std::clamp(static_cast<int>(v * 5.0f), 0, 4);
  // Every glyph has a stem on its left; the other dots come from the code's bits.
  if (column == 0) return true;
  return ((Hash32(code) >> (row * 2 + column - 1)) & 1U) != 0;
}

// The darkening of the marks burnt into a block's front face: a row of glyphs in a frame.
float StampDarkening(const Primitive& prim, const Eigen::Vector3f& local) {
  const float hw = prim.half.x(), hh = prim.half.y();
  const float x = local.x() / hw, y = local.y() / hh;  // -1 .. 1 across the face
  constexpr float kFrameHalfWidth = 0.72f, kFrameHalfHeight = 0.42f, kLine = 0.06f;
  if (std::abs(x) > kFrameHalfWidth || std::abs(y) > kFrameHalfHeight) return 0.0f;
  if (std::abs(x) > kFrameHalfWidth - kLine || std::abs(y) > kFrameHalfHeight - kLine * 1.6f)
    return 0.55f;  // the frame
  constexpr int kGlyphs = 4;
  const float u = (x + kFrameHalfWidth - kLine) / (2 * (kFrameHalfWidth - kLine)) * kGlyphs;
  const float v = (y + kFrameHalfHeight - kLine * 1.6f) / (2 * (kFrameHalfHeight - kLine * 1.6f));
  const int glyph = std::clamp(static_cast<int>(u), 0, kGlyphs - 1);
  const float gu = (u - static_cast<float>(glyph)) * 1.35f - 0.15f;  // a gap between glyphs
  const float gv = v * 1.3f - 0.15f;
  if (gu < 0 || gu >= 1 || gv < 0 || gv >= 1) return 0.0f;
  return GlyphStroke(prim.seed * 7u + static_cast<uint32_t>(glyph), gu, gv) ? 0.5f : 0.0f;
}

// Pressed wood chips: flat chips of their own brightness with sharp borders (smoothed over the
// footprint), a finer texture on them.
float Chips(const Eigen::Vector3f& p, float feature, float contrast, float footprint_m,
            uint32_t seed) {
  const float cell = ValueNoise(p / feature, seed);
  // Three levels per unit of the noise; the noise changes by about 2 per lattice spacing.
  const float x = (cell + 1.0f) * 3.0f;
  const float width = std::min(1.0f, 6.0f * footprint_m / feature);
  const float step = std::floor(x);
  const float soft = width > 0.0f ? step + SmoothStep(1.0f - width, 1.0f, x - step) : step;
  const float level = soft / 3.0f - 1.0f;
  const float fine = BandNoise(p, feature * 0.3f, footprint_m, seed + 5);
  return 1.0f + contrast * (0.8f * level + 0.3f * fine);
}

// Sawn wood (MaterialKind::kWood): streaks along the grain axis `g` much longer than wide, annual
// rings that wander along the board, knots (branches across the grain), pores; weathering,
// cracks, dirt, wet patches and stamps. `face_axis` is the axis of the box face being shaded.
float SawnWood(const Material& m, const Primitive& prim, const Eigen::Vector3f& local,
               int face_axis, float footprint_m) {
  int g = prim.grain_axis;
  if (prim.block) {
    if (m.block_face == Material::BlockFace::kSideGrain) g = 0;  // along the face, horizontal
    if (m.block_face == Material::BlockFace::kEndGrain) g = 2;   // out of the face
  }
  const int a = (g + 1) % 3, b = (g + 2) % 3;
  const uint32_t s = prim.seed;
  const Eigen::Vector3f p = local + prim.texture_offset;
  const float feature = static_cast<float>(m.feature_size_mm) * 1e-3f;
  const float stretch = static_cast<float>(m.grain_stretch);
  float shade;
  if (prim.block && m.block_face == Material::BlockFace::kChipboard) {
    shade = Chips(p, feature * 3.0f, static_cast<float>(m.grain_contrast) * 1.5f, footprint_m, s);
  } else {
    // Streaks: noise stretched along the grain.
    Eigen::Vector3f q = p / feature;
    q[g] /= stretch;
    const float streak = 0.6f * Band(feature, footprint_m) * ValueNoise(q, s) +
                         0.4f * Band(feature / 2.3f, footprint_m) *
                             ValueNoise(q * 2.3f + Eigen::Vector3f(3.1f, 7.7f, 1.3f), s + 1);
    // Rings around the tree's axis (along the grain, off the board), wandering slowly along it.
    const float centre_a = (HashUnit(s * 3 + 1) - 0.5f) * 0.3f;
    const float centre_b = (HashUnit(s * 3 + 2) - 0.5f) * 0.3f + 0.12f;
    const float ring_spacing = 0.003f + 0.005f * HashUnit(s * 3 + 3);
    Eigen::Vector3f w = p / 0.12f;
    w[g] = p[g] / 0.25f;
    const float wander = 0.004f * ValueNoise(w, s + 2);
    const float r = std::hypot(local[a] - centre_a, local[b] - centre_b) + wander;
    const float phase = 0.5f + 0.5f * std::sin(r * (6.2831853f / ring_spacing));
    const float ring = phase * phase * phase * 2.0f - 1.0f;  // thin dark latewood bands
    shade = 1.0f + static_cast<float>(m.grain_contrast) * (0.55f * streak + 0.45f * ring);
    // Knots: branches across the grain (cylinders along axis b), dark cores with rings.
    const float length = 2.0f * prim.half[g], across = 2.0f * prim.half[a];
    const float expected = static_cast<float>(m.knots_per_m2) * length * across;
    const int knots = static_cast<int>(expected + HashUnit(s * 5 + 9));
    for (int k = 0; k < knots && k < 8; ++k) {
      const uint32_t ks = s * 31u + static_cast<uint32_t>(k) * 977u;
      const float radius = 0.006f + 0.014f * HashUnit(ks + 1);
      const float du = (local[g] - (HashUnit(ks + 2) - 0.5f) * length) / (radius * 1.4f);
      const float dv = (local[a] - (HashUnit(ks + 3) - 0.5f) * across) / radius;
      const float e2 = du * du + dv * dv;
      if (e2 > 16.0f) continue;
      const float e = std::sqrt(e2);
      shade *=
          1.0f - 0.45f * std::exp(-2.0f * e2) + 0.12f * std::sin(e * 9.0f) * std::exp(-0.5f * e);
    }
  }
  // Pores: fine isotropic texture.
  shade += static_cast<float>(m.pore_contrast) * BandNoise(p, 0.0011f, footprint_m, s + 4);
  const float board = 0.85f + 0.3f * HashUnit(s * 3 + 4);
  float albedo = static_cast<float>(m.albedo) * board * shade;
  // Weathering greys the wood (less contrast, toward a flat grey) and opens cracks.
  const float weathering = static_cast<float>(m.weathering);
  if (weathering > 0.0f) {
    albedo = albedo * (1.0f - 0.4f * weathering) + 0.4f * weathering * 0.4f;
    // Cracks: thin lines along the grain where the noise (1.5 mm lattice across) is near zero;
    // the noise changes by about 1 per lattice spacing.
    Eigen::Vector3f c = p / 0.0015f;
    c[g] = p[g] / 0.08f;
    const float crack = ValueNoise(c, s + 6);
    albedo *= 1.0f - 0.45f * LineCoverage(crack, 0.05f * weathering, footprint_m / 0.0015f);
  }
  if (m.dirt > 0.0) {
    const float blotch = ValueNoise(p * 30.0f, s + 11);
    albedo *= 1.0f - static_cast<float>(m.dirt) * std::clamp(blotch * 1.5f + 0.3f, 0.0f, 1.0f);
  }
  if (m.wet > 0.0) {
    const float patch = ValueNoise(p / 0.15f, s + 13);
    albedo *= 1.0f - 0.4f * static_cast<float>(m.wet) * SmoothStep(0.05f, 0.35f, patch);
  }
  if (m.stamps && prim.block && face_axis == 2 && local.z() < 0.0f)
    albedo *= 1.0f - StampDarkening(prim, local);
  return albedo;
}

float Chessboard(const Shader& shader, const Eigen::Vector3f& local, const Primitive& prim) {
  // The board's frame has its origin at the box centre; squares are counted from its corner.
  const float x = local.x() + prim.half.x() - shader.margin_m;
  const float y = local.y() + prim.half.y() - shader.margin_m;
  const float white = static_cast<float>(shader.material.albedo);
  if (x < 0 || y < 0 || x >= shader.board_squares_x * shader.square_m ||
      y >= shader.board_squares_y * shader.square_m) {
    return white;
  }
  const int i = static_cast<int>(x / shader.square_m);
  const int j = static_cast<int>(y / shader.square_m);
  return ((i + j) & 1) ? white : 0.04f;
}

}  // namespace

float ValueNoise(const Eigen::Vector3f& p, uint32_t seed) {
  const NoiseTable& table = Table();
  const float fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
  const int x = (static_cast<int>(fx) + static_cast<int>(seed)) & 255;
  const int y = (static_cast<int>(fy) + static_cast<int>(seed >> 8)) & 255;
  const int z = (static_cast<int>(fz) + static_cast<int>(seed >> 16)) & 255;
  const float u = Smooth(p.x() - fx), v = Smooth(p.y() - fy), w = Smooth(p.z() - fz);
  const uint8_t* perm = table.perm;
  const int a = perm[x] + y, b = perm[x + 1] + y;
  const int aa = perm[a] + z, ab = perm[a + 1] + z, ba = perm[b] + z, bb = perm[b + 1] + z;
  const float* value = table.value;
  const float c000 = value[perm[aa]], c100 = value[perm[ba]];
  const float c010 = value[perm[ab]], c110 = value[perm[bb]];
  const float c001 = value[perm[aa + 1]], c101 = value[perm[ba + 1]];
  const float c011 = value[perm[ab + 1]], c111 = value[perm[bb + 1]];
  const float x00 = c000 + u * (c100 - c000), x10 = c010 + u * (c110 - c010);
  const float x01 = c001 + u * (c101 - c001), x11 = c011 + u * (c111 - c011);
  const float y0 = x00 + v * (x10 - x00), y1 = x01 + v * (x11 - x01);
  return y0 + w * (y1 - y0);
}

namespace {

// Whether a point of a box's front face lies in one of its punched slots (Material::hole_*):
// two columns, from the face's top every hole_pitch_mm.
bool InHole(const Material& m, const Primitive& prim, const Eigen::Vector3f& local) {
  const float pitch = static_cast<float>(m.hole_pitch_mm) * 1e-3f;
  const float width = static_cast<float>(m.hole_width_mm) * 1e-3f;
  const float height = static_cast<float>(m.hole_height_mm) * 1e-3f;
  const float inset = static_cast<float>(m.hole_inset_mm) * 1e-3f;
  const float from_edge = prim.half.x() - std::abs(local.x());
  if (from_edge < inset || from_edge > inset + width) return false;
  const float along = local.y() + prim.half.y();
  return along - pitch * std::floor(along / pitch) < height;
}

float SurfaceAlbedo(const Shader& shader, const Primitive& prim, const Eigen::Vector3f& local,
                    int face_axis, float footprint_m) {
  if (shader.chessboard) return Chessboard(shader, local, prim);
  const Material& m = shader.material;
  const float albedo = static_cast<float>(m.albedo);
  const float contrast = static_cast<float>(m.texture_contrast);
  const float feature = static_cast<float>(m.feature_size_mm) * 1e-3f;
  const Eigen::Vector3f p = local + prim.texture_offset;
  switch (m.kind) {
    case MaterialKind::kWoodNew:
      return Wood(m, prim, local, 0.0f, footprint_m);
    case MaterialKind::kWoodDirty:
      return Wood(m, prim, local, 0.45f, footprint_m);
    case MaterialKind::kTextureless:
      return albedo;
    case MaterialKind::kSlats: {
      // Bright and dark slats repeating along x; a trace of texture within each.
      const float period = static_cast<float>(m.slat_period_mm) * 1e-3f;
      const float phase = p.x() / period - std::floor(p.x() / period);
      const float slat = phase < 0.5f ? 1.0f : -1.0f;
      return albedo * (1.0f + 0.35f * slat + 0.02f * BandNoise(p, feature, footprint_m, prim.seed));
    }
    case MaterialKind::kWood:
      return SawnWood(m, prim, local, face_axis, footprint_m);
    case MaterialKind::kChipboard:
      return albedo * Chips(p, feature, contrast, footprint_m, prim.seed);
    case MaterialKind::kStretchWrap: {
      // Film round a load: soft vertical folds, bright where a fold faces the light.
      const Eigen::Vector3f q(p.x() / feature, p.y() / (feature * 5.0f), p.z() / feature);
      const float fold = Band(feature, footprint_m) * ValueNoise(q, prim.seed);
      return albedo * (1.0f + contrast * fold + 0.6f * std::max(0.0f, fold - 0.55f) * 2.0f);
    }
    case MaterialKind::kPlastic:
    case MaterialKind::kPainted:
    case MaterialKind::kConcrete:
    case MaterialKind::kRackPaint:
    case MaterialKind::kCardboard:
    case MaterialKind::kSteel:
      return albedo * (1.0f + contrast * Fractal(p, feature, footprint_m, prim.seed));
  }
  return albedo;
}

}  // namespace

float Albedo(const Shader& shader, const Primitive& prim, const Eigen::Vector3f& local,
             int face_axis, float footprint_m) {
  const float albedo = SurfaceAlbedo(shader, prim, local, face_axis, footprint_m);
  const Material& m = shader.material;
  if (m.hole_pitch_mm > 0.0 && face_axis == 2 && local.z() < 0.0f && InHole(m, prim, local)) {
    return albedo * static_cast<float>(m.hole_inside_share);
  }
  return albedo;
}

}  // namespace pallet::synth
