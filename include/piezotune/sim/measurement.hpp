#pragma once
// Sensor model: y_k = Q(x_{k-d}) + sigma_y * n_k (docs/design.md "Plant"'s order), with Q
// rounding to the quantisation step q (q = 0: no quantisation), n_k seeded white
// Gaussian noise and d a delay in samples between the deflection and the measurement
// the controller sees. With noise_before_quantization, y_k = Q(x_{k-d} + sigma_y * n_k),
// as in an ADC: the noise dithers the quantiser, so the quantisation error is no longer
// a fixed function of the deflection (the same for every seed).

#include <array>
#include <cmath>
#include <cstdint>

#include "piezotune/model/fields.hpp"
#include "piezotune/model/scalar.hpp"
#include "piezotune/sim/random.hpp"

namespace piezotune {

inline constexpr int kMaxMeasurementDelay = 64;  // samples

struct MeasurementModel {
  double quantization = 0.0;               // q [m]; the paper's Keyence LC2420: 50e-9
  double noise_std = 0.0;                  // sigma_y [m]
  int delay = 0;                           // d [samples], 0..kMaxMeasurementDelay
  bool noise_before_quantization = false;  // ADC order, see above

  void Validate() const;  // throws InputError naming the field
};

template <typename F, typename... P>
requires(std::is_same_v<std::remove_const_t<P>, MeasurementModel>&&...) void VisitFields(F&& f,
                                                                                         P&... p) {
  f("quantization", p.quantization...);
  f("noise_std", p.noise_std...);
  f("delay", p.delay...);
  f("noise_before_quantization", p.noise_before_quantization...);
}

// The reading from the delayed deflection and the draw n_k (used where noise_std > 0), in
// the order above, for a scalar or a SIMD batch of lanes (each with its own sensor).
template <typename T, typename Mask>
T SensorReading(const T& delayed, const T& draw, const T& noise_std, const T& quantization,
                const Mask& noise_first) {
  using O = Ops<T>;
  const T zero(0.0);
  const auto has_noise = noise_std > zero;
  const auto has_quantization = quantization > zero;
  T y = O::Select(noise_first & has_noise, delayed + noise_std * draw, delayed);
  if (O::Any(has_quantization))  // a lane without a quantiser divides by 1 and keeps y
    y = O::Select(has_quantization,
                  quantization * O::Round(y / O::Select(has_quantization, quantization, T(1.0))),
                  y);
  return O::Select((!noise_first) & has_noise, y + noise_std * draw, y);
}

// Run-time state of the sensor for one run.
class Sensor {
 public:
  Sensor(const MeasurementModel& model, std::uint64_t seed) : model_(model), random_(seed) {}

  // Feeds the deflection at t_k and returns the measurement y_k.
  double Measure(double x) {
    double delayed = x;
    if (model_.delay > 0) {
      const int slot = count_ % (model_.delay + 1);
      history_[slot] = x;
      const int oldest = (count_ + 1) % (model_.delay + 1);
      delayed = count_ >= model_.delay ? history_[oldest] : 0.0;
    }
    ++count_;
    const double draw = model_.noise_std > 0.0 ? random_.Normal() : 0.0;
    return SensorReading(delayed, draw, model_.noise_std, model_.quantization,
                         model_.noise_before_quantization);
  }

 private:
  MeasurementModel model_;
  Random random_;
  std::array<double, kMaxMeasurementDelay + 1> history_{};
  int count_ = 0;
};

}  // namespace piezotune
