#include "pallet/synth/sensor.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <opencv2/core/utility.hpp>

#include "../core/require.h"

namespace pallet {
namespace {

constexpr char kSensor[] = "sensor: ";  // what Check()'s errors begin with

inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// A counter-based generator: the numbers of one pixel depend on its key alone.
class PixelRandom {
 public:
  explicit PixelRandom(uint64_t key) : state_(key) {}
  double Uniform() {  // in (0, 1)
    state_ = SplitMix64(state_);
    return (static_cast<double>(state_ >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  }
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double r = std::sqrt(-2.0 * std::log(Uniform()));
    const double phi = 2.0 * M_PI * Uniform();
    spare_ = r * std::sin(phi);
    has_spare_ = true;
    return r * std::cos(phi);
  }
  // Poisson by inversion for small means, a normal approximation above (where the two differ
  // by far less than the 5% the model is held to).
  double Poisson(double mean) {
    if (mean <= 0.0) return 0.0;
    if (mean > 30.0) return mean + std::sqrt(mean) * Normal();
    const double limit = std::exp(-mean);
    double product = Uniform();
    int count = 0;
    while (product > limit) {
      product *= Uniform();
      ++count;
    }
    return count;
  }

 private:
  uint64_t state_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace

void SensorOptions::Check() const {
  Require(std::isfinite(quantum_efficiency) && quantum_efficiency > 0 && quantum_efficiency <= 1,
          kSensor, "quantum_efficiency must be in (0, 1]");
  Require(std::isfinite(system_gain_dn_per_e) && system_gain_dn_per_e > 0, kSensor,
          "system_gain_dn_per_e must be positive");
  Require(std::isfinite(dark_noise_e) && dark_noise_e >= 0, kSensor, "dark_noise_e must be >= 0");
  Require(std::isfinite(dark_signal_e) && dark_signal_e >= 0, kSensor,
          "dark_signal_e must be >= 0");
  Require(std::isfinite(saturation_capacity_e) && saturation_capacity_e > 0, kSensor,
          "saturation_capacity_e must be positive");
  Require(bit_depth >= 8 && bit_depth <= 16, kSensor, "bit_depth must be between 8 and 16");
  Require(std::isfinite(exposure_ms) && exposure_ms > 0, kSensor, "exposure_ms must be positive");
}

double SensorOptions::MeanGreyValue(double photons) const {
  return system_gain_dn_per_e * (quantum_efficiency * photons + dark_signal_e);
}

double SensorOptions::GreyValueVariance(double photons) const {
  const double k = system_gain_dn_per_e;
  return k * k * (dark_noise_e * dark_noise_e + quantum_efficiency * photons) + 1.0 / 12.0;
}

cv::Mat ApplySensor(const SensorOptions& options, const cv::Mat& photons, uint64_t seed,
                    uint64_t stream) {
  CV_Assert(photons.type() == CV_32F);
  const int type = options.bit_depth == 8 ? CV_8U : CV_16U;
  cv::Mat out(photons.size(), type);
  const double max_value = options.MaxGreyValue();
  const uint64_t base = SplitMix64(SplitMix64(seed) ^ (stream * 0xd1b54a32d192ed03ULL));
  const int width = photons.cols;
  cv::parallel_for_(cv::Range(0, photons.rows), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      const float* in = photons.ptr<float>(v);
      for (int u = 0; u < width; ++u) {
        const double mean_e = options.quantum_efficiency * std::max(0.0f, in[u]);
        double electrons;
        if (options.noise) {
          PixelRandom random(base ^ SplitMix64(static_cast<uint64_t>(v) * width + u));
          electrons = random.Poisson(mean_e) + options.dark_signal_e +
                      options.dark_noise_e * random.Normal();
        } else {
          electrons = mean_e + options.dark_signal_e;
        }
        electrons = std::min(electrons, options.saturation_capacity_e);
        const double grey =
            std::clamp(std::floor(options.system_gain_dn_per_e * electrons + 0.5), 0.0, max_value);
        if (type == CV_8U) {
          out.ptr<uint8_t>(v)[u] = static_cast<uint8_t>(grey);
        } else {
          out.ptr<uint16_t>(v)[u] = static_cast<uint16_t>(grey);
        }
      }
    }
  });
  return out;
}

}  // namespace pallet
