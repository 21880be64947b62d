#pragma once

// Procedural solid textures for the renderer. Internal to src/synth.

#include <cstdint>

#include <Eigen/Core>

#include "raycaster.h"

namespace pallet::synth {

// A 32-bit integer hash with good avalanche (for lattice noise and per-part variation).
inline uint32_t Hash32(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

// A uniform number in [0, 1) from a hash.
inline float HashUnit(uint32_t x) {
  return static_cast<float>(Hash32(x) >> 8) * (1.0f / 16777216.0f);
}

// Value noise in [-1, 1] on the integer lattice, smoothly interpolated.
float ValueNoise(const Eigen::Vector3f& p, uint32_t seed);

// The albedo of a surface point. `local` is the point in the box's frame; `primitive` gives the
// box, its seed and its grain axis; `face_axis` the axis of the box face the point lies on.
// `footprint_m` is the distance between the renderer's samples on the surface there: texture
// finer than the samples resolve is filtered out (SPEC §5: the pixels integrate the scene; what
// the samples cannot resolve would alias, and differently in the two views). 0: unfiltered.
float Albedo(const Shader& shader, const Primitive& primitive, const Eigen::Vector3f& local,
             int face_axis, float footprint_m = 0.0f);

}  // namespace pallet::synth
