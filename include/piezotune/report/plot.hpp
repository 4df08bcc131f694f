#pragma once
// Plots for the HTML report, drawn by gnuplot (Debian `gnuplot-nox`) with its SVG
// terminal. A Plot is a description (series, axis labels with units, reference lines);
// gnuplot does the drawing: axes, ticks, legends and text layout. All plots of a report
// are rendered by one gnuplot process, data inlined as datablocks, no temporary data
// files beside the script.

#include <optional>
#include <string>
#include <vector>

namespace piezotune::report {

struct Series {
  std::string title;         // legend entry
  std::vector<double> x, y;  // same length; non-finite points are skipped by gnuplot
  std::string color;         // "#rrggbb"; empty: the palette colour of its index
  bool points = false;       // markers instead of a line (size 0.5 * line_width)
  bool dashed = false;
  bool bars = false;        // a bar (box 0.6 wide) from y = 0 at each x, instead of a line
  double line_width = 1.5;  // [px]
};

// A horizontal (y = value) or vertical (x = value) reference line with its legend.
struct ReferenceLine {
  double value = 0.0;
  std::string title;
  std::string color = "#b00020";
  bool dashed = true;
};

struct Plot {
  std::string title;
  std::string x_label, y_label;  // with units: "t [ms]", "x [µm]"
  std::vector<Series> series;
  std::vector<ReferenceLine> horizontal, vertical;
  bool log_x = false;
  std::optional<std::pair<double, double>> x_range, y_range;
  std::string key = "top right";  // gnuplot `set key` position, "off" for none
  bool x_tics = true;             // false: no tick marks or numbers on the x axis
  int width = 620, height = 360;  // [px]
  // Non-empty: the plot is these panels side by side (each its own axes, labels, series
  // and lines) under `title`; the plot's own series, lines and axes are not drawn.
  std::vector<Plot> panels;
};

// Keeps at most about `max_points` of (x, y) for drawing: the first and last sample and,
// in each of max_points/2 equal index buckets, the samples of the bucket's minimum and
// maximum y in their order, so peaks and the envelope of chattering signals survive.
// Returns the kept indices (sorted). max_points >= 4.
std::vector<std::size_t> DownsampleIndices(const std::vector<double>& y, std::size_t max_points);

// Series from (x, y), downsampled as above.
Series MakeSeries(std::string title, const std::vector<double>& x, const std::vector<double>& y,
                  std::size_t max_points, std::string color = "");

// True if a `gnuplot` executable is on PATH.
bool GnuplotAvailable();

// Renders every plot to an SVG document (the <svg> element only, no XML prolog), in
// order. The element ids inside each SVG are prefixed with "<id_prefix><index>_" so
// that many plots can be inlined into one HTML page. Throws std::runtime_error naming
// gnuplot's message if gnuplot is missing or fails.
std::vector<std::string> RenderSvg(const std::vector<Plot>& plots,
                                   const std::string& id_prefix = "p");

// The gnuplot script RenderSvg runs (for tests and debugging); outputs are
// "<folder>/plot_<i>.svg".
std::string GnuplotScript(const std::vector<Plot>& plots, const std::string& folder);

}  // namespace piezotune::report
