// Reads a model.json (e.g. data/paper_model.json) and prints its plant's resonance and
// hysteresis saturation. Bad input is reported as one line, exit code 2.
#include <cstdio>
#include <exception>
#include <numbers>

#include "piezotune/io/model_file.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: read_model <model.json>\n");
    return 2;
  }
  try {
    const piezotune::ModelFile model = piezotune::ReadModelFile(argv[1]);
    const piezotune::PlantParameters& plant = model.parameters;
    std::printf("natural frequency %.1f Hz, damping ratio %.4f, hysteresis saturation %.3g m\n",
                plant.natural_frequency() / (2 * std::numbers::pi), plant.damping_ratio(),
                plant.hysteresis_saturation());
  } catch (const std::exception& error) {
    std::fprintf(stderr, "%s\n", error.what());
    return 2;
  }
  return 0;
}
