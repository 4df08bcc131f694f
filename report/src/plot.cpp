#include "piezotune/report/plot.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "piezotune/error.hpp"

namespace piezotune::report {

namespace {

// Colour-blind-safe defaults (Tableau 10), in series order.
constexpr const char* kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                    "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"};
constexpr std::size_t kPaletteSize = sizeof(kPalette) / sizeof(kPalette[0]);

// A gnuplot double-quoted string.
std::string Quote(const std::string& text) {
  std::string out = "\"";
  for (const char ch : text) {
    if (ch == '"' || ch == '\\') out += '\\';
    if (ch == '\n') {
      out += "\\n";
      continue;
    }
    out += ch;
  }
  return out + "\"";
}

std::string Num(double v) {
  if (!std::isfinite(v)) return "NaN";
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", v);
  return text;
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string XmlEscape(const std::string& text) {
  std::string out;
  for (const char ch : text) {
    switch (ch) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      default:
        out += ch;
    }
  }
  return out;
}

// Prefixes the ids an SVG defines and every local reference to them: id='X',
// href='#X' (also xlink:href) and url(#X), either quote.
std::string PrefixIds(const std::string& svg, const std::string& prefix) {
  std::string out;
  out.reserve(svg.size() + svg.size() / 50);
  std::size_t i = 0;
  auto starts = [&](std::size_t at, const char* token) {
    return svg.compare(at, std::char_traits<char>::length(token), token) == 0;
  };
  while (i < svg.size()) {
    if ((starts(i, " id='") || starts(i, " id=\""))) {
      out.append(svg, i, 5);
      out += prefix;
      i += 5;
    } else if (starts(i, "href='#") || starts(i, "href=\"#")) {
      out.append(svg, i, 7);
      out += prefix;
      i += 7;
    } else if (starts(i, "url(#")) {
      out.append(svg, i, 5);
      out += prefix;
      i += 5;
    } else {
      out += svg[i++];
    }
  }
  return out;
}

}  // namespace

std::vector<std::size_t> DownsampleIndices(const std::vector<double>& y, std::size_t max_points) {
  const std::size_t n = y.size();
  std::vector<std::size_t> keep;
  max_points = std::max<std::size_t>(max_points, 4);
  if (n <= max_points) {
    keep.resize(n);
    for (std::size_t i = 0; i < n; ++i) keep[i] = i;
    return keep;
  }
  const std::size_t buckets = (max_points - 2) / 2;
  keep.push_back(0);
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t lo = 1 + (n - 2) * b / buckets, hi = 1 + (n - 2) * (b + 1) / buckets;
    if (lo >= hi) continue;
    std::size_t imin = lo, imax = lo;
    for (std::size_t i = lo; i < hi; ++i) {
      // NaN never wins a comparison, so a bucket of finite values keeps finite extremes.
      if (y[i] < y[imin] || std::isnan(y[imin])) imin = i;
      if (y[i] > y[imax] || std::isnan(y[imax])) imax = i;
    }
    keep.push_back(std::min(imin, imax));
    if (imin != imax) keep.push_back(std::max(imin, imax));
  }
  keep.push_back(n - 1);
  return keep;
}

Series MakeSeries(std::string title, const std::vector<double>& x, const std::vector<double>& y,
                  std::size_t max_points, std::string color) {
  if (x.size() != y.size()) throw InputError("MakeSeries: x and y differ in length");
  Series s;
  s.title = std::move(title);
  s.color = std::move(color);
  for (const std::size_t i : DownsampleIndices(y, max_points)) {
    s.x.push_back(x[i]);
    s.y.push_back(y[i]);
  }
  return s;
}

bool GnuplotAvailable() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

namespace {

// One plot's axes, data and items (after `set output`, or as one panel of a multiplot);
// its datablocks are named "$<data>_<series>".
void WritePanel(std::ostringstream& g, const Plot& plot, const std::string& data) {
  for (std::size_t s = 0; s < plot.series.size(); ++s) {
    const Series& series = plot.series[s];
    g << "$" << data << "_" << s << " << EOD\n";
    for (std::size_t i = 0; i < series.x.size() && i < series.y.size(); ++i)
      g << Num(series.x[i]) << ' ' << Num(series.y[i]) << '\n';
    g << "EOD\n";
  }
  g << "set title " << Quote(plot.title) << " font ',14'\n"
    << "set xlabel " << Quote(plot.x_label) << "\n"
    << "set ylabel " << Quote(plot.y_label) << "\n"
    << "set grid lc rgb '#d0d0d0'\n"
    << "set border lc rgb '#404040'\n"
    << "set tics nomirror\n"
    << "set format y '%g'\n";
  if (std::any_of(plot.series.begin(), plot.series.end(), [](const Series& s) { return s.bars; }))
    g << "set boxwidth 0.6 absolute\n";
  if (!plot.x_tics) g << "unset xtics\n";
  if (plot.key == "off")
    g << "unset key\n";
  else
    g << "set key " << plot.key << " box opaque samplen 2.5 spacing 1.1\n";
  if (plot.log_x) g << "set logscale x\nset format x '%g'\n";
  if (plot.x_range)
    g << "set xrange [" << Num(plot.x_range->first) << ":" << Num(plot.x_range->second) << "]\n";
  if (plot.y_range)
    g << "set yrange [" << Num(plot.y_range->first) << ":" << Num(plot.y_range->second) << "]\n";
  std::vector<std::string> items;
  for (std::size_t s = 0; s < plot.series.size(); ++s) {
    const Series& series = plot.series[s];
    if (series.x.empty()) continue;
    const std::string color = series.color.empty() ? kPalette[s % kPaletteSize] : series.color;
    std::ostringstream item;
    item << "$" << data << "_" << s << " using 1:2 with "
         << (series.bars     ? std::string("boxes fs solid 0.7 noborder")
             : series.points ? "points pt 7 ps " + Num(0.5 * series.line_width)
                             : "lines lw " + Num(series.line_width))
         << (series.dashed ? " dt 2" : "") << " lc rgb '" << color << "' title "
         << Quote(series.title);
    items.push_back(item.str());
  }
  for (const ReferenceLine& line : plot.horizontal) {
    std::ostringstream item;
    item << "(" << Num(line.value) << ") with lines lw 1.2" << (line.dashed ? " dt 2" : "")
         << " lc rgb '" << line.color << "' title " << Quote(line.title);
    items.push_back(item.str());
  }
  for (std::size_t v = 0; v < plot.vertical.size(); ++v) {
    const ReferenceLine& line = plot.vertical[v];
    g << "set arrow " << v + 1 << " from first " << Num(line.value) << ", graph 0 to first "
      << Num(line.value) << ", graph 1 nohead lw 1.2" << (line.dashed ? " dt 2" : "") << " lc rgb '"
      << line.color << "'\n";
    // The arrow has no legend entry; an empty series with the same style gives it one.
    std::ostringstream item;
    item << "NaN with lines lw 1.2" << (line.dashed ? " dt 2" : "") << " lc rgb '" << line.color
         << "' title " << Quote(line.title);
    items.push_back(item.str());
  }
  if (items.empty()) items.push_back("NaN notitle");
  g << "plot ";
  for (std::size_t i = 0; i < items.size(); ++i) g << (i ? ", \\\n     " : "") << items[i];
  g << "\n";
}

}  // namespace

std::string GnuplotScript(const std::vector<Plot>& plots, const std::string& folder) {
  std::ostringstream g;
  g << "set encoding utf8\n";
  for (std::size_t p = 0; p < plots.size(); ++p) {
    const Plot& plot = plots[p];
    g << "\n# plot " << p << ": " << plot.title << "\n"
      << "reset\n"
      << "set terminal svg size " << plot.width << "," << plot.height
      << " noenhanced font 'DejaVu Sans,13' background '#ffffff'\n"
      << "set output " << Quote(folder + "/plot_" + std::to_string(p) + ".svg") << "\n";
    const std::string data = "d" + std::to_string(p);
    if (plot.panels.empty()) {
      WritePanel(g, plot, data);
    } else {
      g << "set multiplot layout 1," << plot.panels.size() << " title " << Quote(plot.title)
        << " font ',14'\n";
      for (std::size_t i = 0; i < plot.panels.size(); ++i) {
        if (i) g << "reset\n";
        WritePanel(g, plot.panels[i], data + "_" + std::to_string(i));
      }
      g << "unset multiplot\n";
    }
    g << "unset output\n";
  }
  return g.str();
}

std::vector<std::string> RenderSvg(const std::vector<Plot>& plots, const std::string& id_prefix) {
  if (plots.empty()) return {};
  if (!GnuplotAvailable())
    throw std::runtime_error(
        "gnuplot not found on PATH: the report draws its plots with gnuplot "
        "(Debian: apt-get install gnuplot-nox, or run scripts/install_deps.sh)");
  std::string pattern =
      (std::filesystem::temp_directory_path() / "piezotune_report_XXXXXX").string();
  if (!::mkdtemp(pattern.data()))
    throw std::runtime_error("cannot create a temporary folder for gnuplot");
  const std::filesystem::path folder = pattern;
  struct Cleanup {
    std::filesystem::path path;
    ~Cleanup() {
      std::error_code ignored;
      std::filesystem::remove_all(path, ignored);
    }
  } cleanup{folder};
  {
    std::ofstream script(folder / "plots.gp", std::ios::binary);
    script << GnuplotScript(plots, folder.string());
    if (!script) throw std::runtime_error("cannot write the gnuplot script to " + folder.string());
  }
  const std::string command = "gnuplot '" + (folder / "plots.gp").string() + "' >'" +
                              (folder / "gnuplot.log").string() + "' 2>&1";
  if (std::system(command.c_str()) != 0) {
    std::string log = ReadFile(folder / "gnuplot.log");
    if (log.size() > 2000) log = log.substr(0, 2000) + "...";
    throw std::runtime_error("gnuplot failed: " + log);
  }
  std::vector<std::string> svgs;
  for (std::size_t p = 0; p < plots.size(); ++p) {
    std::string svg = ReadFile(folder / ("plot_" + std::to_string(p) + ".svg"));
    const std::size_t start = svg.find("<svg");
    if (start == std::string::npos)
      throw std::runtime_error("gnuplot wrote no SVG for plot '" + plots[p].title + "'");
    svg.erase(0, start);
    const std::string generic = "<title>Gnuplot</title>";
    if (const std::size_t at = svg.find(generic); at != std::string::npos)
      svg.replace(at, generic.size(), "<title>" + XmlEscape(plots[p].title) + "</title>");
    svgs.push_back(PrefixIds(svg, id_prefix + std::to_string(p) + "_"));
  }
  return svgs;
}

}  // namespace piezotune::report
