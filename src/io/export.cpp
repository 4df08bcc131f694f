#include "piezotune/io/export.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "piezotune/error.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/model/constraint.hpp"
#include "piezotune/model/name_table.hpp"

namespace piezotune {

using detail::FindByName;
using detail::NameList;
using detail::NameOf;
using detail::NameTable;

namespace {

// MATLAB's namelengthmax.
constexpr std::size_t kMatlabMaxIdentifier = 63;
constexpr const char* kPrefix = "piezotune_gains_";
constexpr std::pair<const char*, ExportFormat> kFormats[] = {{"json", ExportFormat::kJson},
                                                             {"c-header", ExportFormat::kCHeader},
                                                             {"matlab", ExportFormat::kMatlab},
                                                             {"csv", ExportFormat::kCsv}};

const char* kUnitsNote =
    "Units (SI): beta [m^(1/2)/s], alpha [m/s^2], lambda1, lambda2 [1/s], gamma [1/s], "
    "theta_max [m], sample_time Ts [s], saturation U [V] (the largest |v|), amplifier range "
    "[u_min, u_max] [V], "
    "harmonic_gain [1/s], harmonic_phase [rad], frequency [Hz].";

std::string Number(double value, const std::string& where) {
  return ExportNumber(value, "gain table: " + where);
}

// Validated numbers of one column, in one place for all formats.
struct ColumnValues {
  std::string identifier;
  const GainColumn* column;
  std::string beta, alpha, lambda1, lambda2, gamma;
  bool bounded;
  std::string theta_max;  // empty when unbounded
  // The internal model of the period (docs/design.md, "The internal model of the period"): H, its
  // gain, H phases, and the reference's frequency it follows (0 when not a sine: the term is off).
  int harmonics = 0;
  std::string harmonic_gain, frequency;
  std::vector<std::string> harmonic_phase;
  // The phases separated by `separator`, padded with "0" to `count` entries.
  std::string Phases(const char* separator, std::size_t count = 0) const {
    std::string out;
    for (std::size_t h = 0; h < std::max(count, harmonic_phase.size()); ++h)
      out +=
          (h ? separator : "") + (h < harmonic_phase.size() ? harmonic_phase[h] : std::string("0"));
    return out;
  }
};

// Everything every format writes, validated once: the columns, Ts and U.
struct TableValues {
  std::vector<ColumnValues> columns;
  std::string sample_time, saturation, u_min, u_max;
};

TableValues Values(const GainTable& table) {
  TableValues values;
  values.sample_time = Number(table.sample_time, "/sample_time");
  values.saturation = Number(table.saturation.scale(), "/saturation");
  values.u_min = Number(table.saturation.min, "/saturation");
  values.u_max = Number(table.saturation.max, "/saturation");
  std::vector<ColumnValues>& out = values.columns;
  std::map<std::string, std::string> seen;  // identifier -> column name
  for (std::size_t i = 0; i < table.columns.size(); ++i) {
    const GainColumn& c = table.columns[i];
    const std::string where = "/columns/" + std::to_string(i) + "/gains/";
    ColumnValues v;
    v.identifier = ColumnIdentifier(c.name);
    if (auto [it, inserted] = seen.emplace(v.identifier, c.name); !inserted)
      throw InputError("gain table: columns '" + it->second + "' and '" + c.name +
                       "' both export as identifier '" + kPrefix + v.identifier + "'; rename one");
    v.column = &c;
    v.beta = Number(c.gains.beta, where + "beta");
    v.alpha = Number(c.gains.alpha, where + "alpha");
    v.lambda1 = Number(c.gains.lambda1, where + "lambda1");
    v.lambda2 = Number(c.gains.lambda2, where + "lambda2");
    v.gamma = Number(c.gains.gamma, where + "gamma");
    v.bounded = std::isfinite(c.gains.theta_max);
    if (v.bounded)
      v.theta_max = Number(c.gains.theta_max, where + "theta_max");
    else if (std::isnan(c.gains.theta_max))
      Number(c.gains.theta_max, where + "theta_max");
    v.harmonics = table.variant_of(c).harmonics;
    v.harmonic_gain = Number(c.gains.harmonic_gain, where + "harmonic_gain");
    for (std::size_t h = 0; h < c.gains.harmonic_phase.size(); ++h)
      v.harmonic_phase.push_back(
          Number(c.gains.harmonic_phase[h], where + "harmonic_phase/" + std::to_string(h)));
    v.frequency = Number(c.reference.periodic() ? c.reference.frequency : 0.0,
                         "/columns/" + std::to_string(i) + "/reference");
    out.push_back(std::move(v));
  }
  return values;
}

std::string CString(const std::string& text) {
  std::string out = "\"";
  for (const unsigned char ch : text) {
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += static_cast<char>(ch);
    } else if (ch == '?') {
      out += "\\?";  // no trigraphs under -std=c99
    } else if (ch < 0x20 || ch >= 0x7f) {
      char octal[8];
      std::snprintf(octal, sizeof octal, "\\%03o", ch);
      out += octal;
    } else {
      out += static_cast<char>(ch);
    }
  }
  return out + "\"";
}

std::string MatlabString(const std::string& text, const std::string& what) {
  std::string out = "'";
  for (const unsigned char ch : text) {
    if (ch < 0x20 || ch == 0x7f)
      throw InputError("gain table: " + what + " '" + CommentText(text) +
                       "' contains a control character; MATLAB strings cannot hold it literally");
    if (ch == '\'') out += '\'';
    out += static_cast<char>(ch);
  }
  return out + "'";
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string out = "\"";
  for (const char ch : text) {
    if (ch == '"') out += '"';
    out += ch;
  }
  return out + "\"";
}

std::string Upper(std::string text) {
  for (char& ch : text)
    if (ch >= 'a' && ch <= 'z') ch = static_cast<char>(ch - 'a' + 'A');
  return text;
}

std::string Provenance(const GainTable& table, const std::string& source) {
  std::ostringstream out;
  out << "gain table " << source << ", exported by piezotune " << ToolkitVersion() << ".\n"
      << "model: " << (table.model_file.empty() ? "(not named)" : table.model_file);
  if (!table.model_sha256.empty()) out << " (sha256 " << table.model_sha256 << ")";
  out << "; seed " << table.seed
      << "; complete: " << (table.complete ? "yes" : "NO (interrupted tune)");
  return out.str();
}

// The header's opening comment (provenance, units, the docs), guard, includes and the
// PIEZOTUNE_UNUSED attribute.
void CHeaderPreamble(std::ostringstream& out, const GainTable& table, const std::string& source) {
  std::istringstream provenance(Provenance(table, source));
  std::string first;
  std::getline(provenance, first);
  out << "/* " << CommentText(first) << "\n";
  for (std::string text; std::getline(provenance, text);) out << " * " << CommentText(text) << "\n";
  out << " * Generated file: edit the gain table and export again instead.\n"
      << " * " << kUnitsNote << "\n"
      << " * Controller: docs/design.md section 5 (bounded adaptive backstepping); observer: "
         "section 4\n"
      << " * (modified super-twisting). Numbers are the shortest text of the exact double.\n"
      << " */\n"
      << "#ifndef PIEZOTUNE_GAINS_H_\n#define PIEZOTUNE_GAINS_H_\n\n"
      << "#include <float.h>\n\n"
      << "#if defined(__GNUC__) || defined(__clang__)\n"
      << "#define PIEZOTUNE_UNUSED __attribute__((unused))\n"
      << "#else\n#define PIEZOTUNE_UNUSED\n#endif\n\n";
}

// The enums of the variant's choices, then the piezotune_gains struct.
void CHeaderTypes(std::ostringstream& out) {
  auto enumeration = [&](const std::string& name, const std::vector<std::string>& values) {
    out << "enum piezotune_" << name << " {";
    for (std::size_t i = 0; i < values.size(); ++i)
      out << (i ? "," : "") << "\n  PIEZOTUNE_" << Upper(name) << "_" << Upper(values[i]) << " = "
          << i;
    out << "\n};\n";
  };
  enumeration("control_law", {"paper", "lyapunov"});
  enumeration("nominal_term", {"none", "state", "reference"});
  enumeration("observer_model", {"paper", "model_based"});
  enumeration("discretization", {"euler", "implicit"});
  enumeration("delay_compensation", {"none", "aligned"});
  out << "\n"
      << "typedef struct piezotune_gains {\n"
      << "  const char *name;                         /* gain-table column */\n"
      << "  const char *reference;                    /* xd(t) the column was tuned for */\n"
      << "  double beta;                              /* observer gain on x1_hat [m^(1/2)/s] */\n"
      << "  double alpha;                             /* observer gain on x2_hat [m/s^2] */\n"
      << "  double lambda1;                           /* backstepping gain [1/s] */\n"
      << "  double lambda2;                           /* backstepping gain [1/s] */\n"
      << "  double gamma;                             /* adaptation gain of theta_hat [1/s] */\n"
      << "  int has_theta_bound;                      /* 1: |theta_hat| <= theta_max, 0: none */\n"
      << "  double theta_max;                         /* [m]; DBL_MAX when has_theta_bound = 0 */\n"
      << "  double sample_time;                       /* controller sample time Ts [s] */\n"
      << "  double saturation;                        /* amplifier limit U [V]: max |v| */\n"
      << "  double u_min;                             /* amplifier range: -U, or e.g. 0 [V] */\n"
      << "  double u_max;                             /* [V] */\n"
      << "  enum piezotune_control_law control_law;\n"
      << "  enum piezotune_nominal_term nominal_term;\n"
      << "  int hysteresis_feedforward;               /* 0 or 1 */\n"
      << "  enum piezotune_observer_model observer_model;\n"
      << "  enum piezotune_discretization discretization;\n"
      << "  int substeps;                             /* observer sub-steps per Ts */\n"
      << "  enum piezotune_delay_compensation delay_compensation;\n"
      << "  double compensated_delay;                 /* d_c [controller samples] */\n"
      << "  int harmonics;                            /* internal model of the period: H, 0 = off "
         "*/\n"
      << "  double harmonic_gain;                     /* its adaptation gain [1/s] */\n"
      << "  double harmonic_phase[" << kMaxHarmonics
      << "];                 /* phi_1..phi_H [rad], then 0 */\n"
      << "  double frequency;                         /* the sine's frequency the term follows "
         "[Hz]; 0: none */\n"
      << "} piezotune_gains;\n\n";
}

// One column's piezotune_gains constant, a field a line.
void CHeaderColumn(std::ostringstream& out, const ColumnValues& c, const Variant& v,
                   const TableValues& table) {
  auto line = [&](const std::string& value, const std::string& field) {
    std::string text = "  " + value + ",";
    if (text.size() < 44) text.append(44 - text.size(), ' ');
    out << text << "/* " << field << " */\n";
  };
  out << "\nstatic const piezotune_gains " << kPrefix << c.identifier << " PIEZOTUNE_UNUSED = {\n";
  line(CString(c.column->name), "name");
  line(CString(c.column->reference.ToString()), "reference");
  line(c.beta, "beta");
  line(c.alpha, "alpha");
  line(c.lambda1, "lambda1");
  line(c.lambda2, "lambda2");
  line(c.gamma, "gamma");
  line(c.bounded ? "1" : "0", "has_theta_bound");
  line(c.bounded ? c.theta_max : "DBL_MAX", "theta_max");
  line(table.sample_time, "sample_time");
  line(table.saturation, "saturation");
  line(table.u_min, "u_min");
  line(table.u_max, "u_max");
  line("PIEZOTUNE_CONTROL_LAW_" + Upper(ToString(v.control_law)), "control_law");
  line("PIEZOTUNE_NOMINAL_TERM_" + Upper(ToString(v.nominal_term)), "nominal_term");
  line(v.hysteresis_feedforward ? "1" : "0", "hysteresis_feedforward");
  line("PIEZOTUNE_OBSERVER_MODEL_" + Upper(ToString(v.observer_model)), "observer_model");
  line("PIEZOTUNE_DISCRETIZATION_" + Upper(ToString(v.discretization)), "discretization");
  line(std::to_string(v.substeps), "substeps");
  line("PIEZOTUNE_DELAY_COMPENSATION_" + Upper(ToString(v.delay_compensation)),
       "delay_compensation");
  line(Number(v.compensated_delay, "compensated_delay"), "compensated_delay");
  line(std::to_string(c.harmonics), "harmonics");
  line(c.harmonic_gain, "harmonic_gain");
  line("{" + c.Phases(", ", kMaxHarmonics) + "}", "harmonic_phase");
  line(c.frequency, "frequency");
  out << "};\n";
}

std::string CHeader(const GainTable& table, const std::string& source) {
  const TableValues values = Values(table);
  std::ostringstream out;
  CHeaderPreamble(out, table, source);
  CHeaderTypes(out);
  out << "#define PIEZOTUNE_NUM_COLUMNS " << values.columns.size() << "\n";
  for (const ColumnValues& c : values.columns)
    CHeaderColumn(out, c, table.variant_of(*c.column), values);
  out << "\nstatic const piezotune_gains *const piezotune_gain_columns[PIEZOTUNE_NUM_COLUMNS] "
         "PIEZOTUNE_UNUSED = {\n";
  for (std::size_t i = 0; i < values.columns.size(); ++i)
    out << "  &" << kPrefix << values.columns[i].identifier
        << (i + 1 < values.columns.size() ? "," : "") << "\n";
  out << "};\n\n#endif /* PIEZOTUNE_GAINS_H_ */\n";
  return out.str();
}

std::string Matlab(const GainTable& table, const std::string& source) {
  const auto [columns, sample_time, saturation, u_min, u_max] = Values(table);
  std::ostringstream out;
  std::istringstream provenance(Provenance(table, source));
  for (std::string text; std::getline(provenance, text);) out << "% " << text << "\n";
  out << "% Generated file: edit the gain table and export again instead.\n"
      << "% " << kUnitsNote << "\n"
      << "% The *_code fields are the integer codes of the C header's enums.\n";
  for (const ColumnValues& c : columns) {
    const Variant& v = table.variant_of(*c.column);
    const std::string name = kPrefix + c.identifier;
    if (name.size() > kMatlabMaxIdentifier)
      throw InputError("gain table: column '" + c.column->name + "' gives the MATLAB identifier '" +
                       name + "', longer than " + std::to_string(kMatlabMaxIdentifier) +
                       " characters; rename the column");
    auto field = [&](const std::string& key, const std::string& value) {
      out << name << "." << key << " = " << value << ";\n";
    };
    out << "\n" << name << " = struct();\n";
    field("name", MatlabString(c.column->name, "column name"));
    field("reference", MatlabString(c.column->reference.ToString(), "reference"));
    field("beta", c.beta);
    field("alpha", c.alpha);
    field("lambda1", c.lambda1);
    field("lambda2", c.lambda2);
    field("gamma", c.gamma);
    field("has_theta_bound", c.bounded ? "true" : "false");
    field("theta_max", c.bounded ? c.theta_max : "Inf");
    field("sample_time", sample_time);
    field("saturation", saturation);
    field("u_min", u_min);
    field("u_max", u_max);
    field("control_law", MatlabString(ToString(v.control_law), "control_law"));
    field("control_law_code", std::to_string(ExportCode(v.control_law)));
    field("nominal_term", MatlabString(ToString(v.nominal_term), "nominal_term"));
    field("nominal_term_code", std::to_string(ExportCode(v.nominal_term)));
    field("hysteresis_feedforward", v.hysteresis_feedforward ? "true" : "false");
    field("observer_model", MatlabString(ToString(v.observer_model), "observer_model"));
    field("observer_model_code", std::to_string(ExportCode(v.observer_model)));
    field("discretization", MatlabString(ToString(v.discretization), "discretization"));
    field("discretization_code", std::to_string(ExportCode(v.discretization)));
    field("substeps", std::to_string(v.substeps));
    field("delay_compensation", MatlabString(ToString(v.delay_compensation), "delay_compensation"));
    field("delay_compensation_code", std::to_string(ExportCode(v.delay_compensation)));
    field("compensated_delay", Number(v.compensated_delay, "compensated_delay"));
    field("harmonics", std::to_string(c.harmonics));
    field("harmonic_gain", c.harmonic_gain);
    field("harmonic_phase", "[" + c.Phases(" ") + "]");
    field("frequency", c.frequency);
  }
  out << "\npiezotune_gain_columns = {";
  for (std::size_t i = 0; i < columns.size(); ++i)
    out << (i ? ", " : "") << kPrefix << columns[i].identifier;
  out << "};\n";
  return out.str();
}

std::string Csv(const GainTable& table) {
  const auto [columns, sample_time, saturation, u_min, u_max] = Values(table);
  std::ostringstream out;
  out << "name,reference,beta,alpha,lambda1,lambda2,gamma,theta_max_m,sample_time_s,saturation_V,u_"
         "min_V,u_max_V,"
         "control_law,nominal_term,hysteresis_feedforward,observer_model,discretization,substeps,"
         "delay_compensation,compensated_delay,harmonics,harmonic_gain,harmonic_phase,frequency_"
         "Hz\n";
  for (const ColumnValues& c : columns) {
    const Variant& v = table.variant_of(*c.column);
    out << CsvField(c.column->name) << ',' << CsvField(c.column->reference.ToString()) << ','
        << c.beta << ',' << c.alpha << ',' << c.lambda1 << ',' << c.lambda2 << ',' << c.gamma << ','
        << (c.bounded ? c.theta_max : "inf") << ',' << sample_time << ',' << saturation << ','
        << u_min << ',' << u_max << ',' << ToString(v.control_law) << ','
        << ToString(v.nominal_term) << ',' << (v.hysteresis_feedforward ? 1 : 0) << ','
        << ToString(v.observer_model) << ',' << ToString(v.discretization) << ',' << v.substeps
        << ',' << ToString(v.delay_compensation) << ','
        << Number(v.compensated_delay, "compensated_delay") << ',' << c.harmonics << ','
        << c.harmonic_gain << ',' << c.Phases(" ") << ',' << c.frequency << '\n';
  }
  return out.str();
}

}  // namespace

ExportFormat ParseExportFormat(const std::string& text) {
  if (const std::optional<ExportFormat> format = FindByName(text, kFormats)) return *format;
  throw InputError("export format '" + text + "' is not one of: " + NameList(kFormats));
}

std::string ToString(ExportFormat format) { return NameOf(format, kFormats); }

int ExportCode(ControlLawForm value) { return value == ControlLawForm::kPaper ? 0 : 1; }
int ExportCode(NominalTerm value) {
  switch (value) {
    case NominalTerm::kNone:
      return 0;
    case NominalTerm::kState:
      return 1;
    case NominalTerm::kReference:
      return 2;
  }
  return -1;
}
int ExportCode(ObserverModel value) { return value == ObserverModel::kPaper ? 0 : 1; }
int ExportCode(DelayCompensation value) { return value == DelayCompensation::kNone ? 0 : 1; }
int ExportCode(ObserverDiscretization value) {
  return value == ObserverDiscretization::kEuler ? 0 : 1;
}

std::string ExportNumber(double value, const std::string& where) {
  if (!std::isfinite(value)) throw InputError(where + ": refusing to export a non-finite value");
  return FormatNumber(value);
}

std::string CommentText(std::string text) {
  for (char& ch : text)
    if (ch == '\n' || ch == '\r') ch = ' ';
  for (std::size_t p; (p = text.find("*/")) != std::string::npos;) text.replace(p, 2, "* /");
  return text;
}

std::string ColumnIdentifier(const std::string& name) {
  std::string out = name;
  for (char& ch : out) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '_';
    if (!ok) ch = '_';
  }
  return out.empty() ? "_" : out;
}

std::string ExportGainTable(const GainTable& table, ExportFormat format,
                            const std::string& source) {
  switch (format) {
    case ExportFormat::kJson:
      return GainTableToJson(table).dump(2) + "\n";
    case ExportFormat::kCHeader:
      return CHeader(table, source);
    case ExportFormat::kMatlab:
      return Matlab(table, source);
    case ExportFormat::kCsv:
      return Csv(table);
  }
  throw InputError("unknown export format");
}

}  // namespace piezotune
