#include "piezotune/tuning/checkpoint.hpp"

#include <bit>
#include <nlohmann/json.hpp>
#include <sstream>
#include <type_traits>

#include "piezotune/error.hpp"
#include "piezotune/io/atomic_file.hpp"
#include "piezotune/io/json_util.hpp"
#include "piezotune/io/sha256.hpp"
#include "piezotune/sim/cluster.hpp"

namespace piezotune {

namespace {

// A field as one unsigned number: a double by its bits, an integer or a bool by its value.
template <class T>
std::uint64_t Encode(const T& v) {
  if constexpr (std::is_same_v<T, double>)
    return std::bit_cast<std::uint64_t>(v);
  else if constexpr (std::is_same_v<T, bool>)
    return v ? 1 : 0;
  else
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(v));
}

template <class T>
void Decode(std::uint64_t bits, T& v) {
  if constexpr (std::is_same_v<T, double>)
    v = std::bit_cast<double>(bits);
  else if constexpr (std::is_same_v<T, bool>)
    v = bits != 0;
  else
    v = static_cast<T>(static_cast<std::int64_t>(bits));
}

nlohmann::json EvaluationToJson(const Evaluation& e) {
  nlohmann::json fields = nlohmann::json::array();
  VisitEvaluationFields(e,
                        [&](const char*, const auto& field) { fields.push_back(Encode(field)); });
  return fields;
}

// Throws nlohmann's errors for a malformed record (the caller stops reading there).
Evaluation EvaluationFromJson(const nlohmann::json& fields) {
  Evaluation e;
  std::size_t i = 0;
  VisitEvaluationFields(
      e, [&](const char*, auto& field) { Decode(fields.at(i++).get<std::uint64_t>(), field); });
  if (i != fields.size()) throw std::out_of_range("checkpoint record: extra fields");
  return e;
}

std::string RecordLine(std::size_t task, const RecordedBatch& batch) {
  nlohmann::json evaluations = nlohmann::json::array();
  for (const Evaluation& e : batch.evaluations) evaluations.push_back(EvaluationToJson(e));
  return nlohmann::json{{"task", task}, {"points", batch.points_hash}, {"evaluations", evaluations}}
      .dump();
}

[[noreturn]] void Refuse(const std::filesystem::path& path, const std::string& why) {
  throw InputError(path.string() + ": " + why);
}

// Rank 0's answer on every rank (each rank reads the same shared file; this keeps them
// from acting on different readings).
std::uint64_t RankZeroValue(std::uint64_t mine) {
  return cluster::AllGatherValues<std::uint64_t>({mine}).front().front();
}

}  // namespace

std::string CheckpointFingerprint(const TuningSpec& spec, const std::string& model_sha256) {
  std::string text =
      SpecToJson(spec).dump() + "\nmodel " + model_sha256 + "\nversion " + ToolkitVersion();
  if (spec.baseline) text += "\nbaseline " + Sha256OfFile(spec.baseline->file);
  return Sha256Hex(text);
}

std::uint64_t PointsHash(const std::vector<std::vector<double>>& points) {
  cluster::Hash64 h;
  h.Add(static_cast<std::uint64_t>(points.size()));
  for (const std::vector<double>& x : points) {
    h.Add(static_cast<std::uint64_t>(x.size()));
    for (const double v : x) h.Add(v);
  }
  return h.value;
}

TuneCheckpoint::TuneCheckpoint(std::filesystem::path path, std::string fingerprint, int ranks)
    : path_(std::move(path)),
      fingerprint_(std::move(fingerprint)),
      ranks_(ranks),
      writer_(cluster::IsOutputRank()) {}

TuneCheckpoint::~TuneCheckpoint() = default;

std::string TuneCheckpoint::Header() const {
  return nlohmann::json{{"schema", kCheckpointSchema},
                        {"version", kCheckpointSchemaVersion},
                        {"fingerprint", fingerprint_},
                        {"ranks", ranks_}}
      .dump();
}

void TuneCheckpoint::Open(bool append) {
  if (!writer_) return;
  out_.open(path_, append ? std::ios::app : std::ios::trunc);
  if (!out_) Refuse(path_, "cannot write the checkpoint");
  if (!append) {
    out_ << Header() << '\n';
    out_.flush();
  }
}

std::unique_ptr<TuneCheckpoint> TuneCheckpoint::Create(const std::filesystem::path& path,
                                                       const std::string& fingerprint, int ranks) {
  if (RankZeroValue(std::filesystem::exists(path) ? 1 : 0))
    Refuse(path,
           "a checkpoint of an unfinished tune is there: continue it with --resume, or remove it "
           "to start over");
  // The file is made with the first record: a run refused at its first batch (ranks that
  // disagree, which MPI_Abort ends without unwinding) leaves none behind.
  return std::unique_ptr<TuneCheckpoint>(new TuneCheckpoint(path, fingerprint, ranks));
}

std::unique_ptr<TuneCheckpoint> TuneCheckpoint::Resume(const std::filesystem::path& path,
                                                       const std::string& fingerprint, int ranks) {
  std::unique_ptr<TuneCheckpoint> c(new TuneCheckpoint(path, fingerprint, ranks));
  std::string text;
  if (std::filesystem::exists(path)) text = ReadWholeFile(path);
  if (RankZeroValue(text.empty() ? 0 : 1) == 0)
    Refuse(path,
           "no checkpoint to resume (tune writes it beside --out as it runs and removes it when "
           "the table is written)");
  std::istringstream lines(text);
  std::string line;
  nlohmann::json header;
  if (std::getline(lines, line)) header = nlohmann::json::parse(line, nullptr, false);
  if (!header.is_object() || header.value("schema", "") != kCheckpointSchema)
    Refuse(path,
           "not a piezotune checkpoint (its first line is no {\"schema\": "
           "\"piezotune.checkpoint\"} header)");
  if (header.value("version", 0) != kCheckpointSchemaVersion)
    Refuse(path, "/version: checkpoint version " + header["version"].dump() +
                     ", this piezotune reads " + std::to_string(kCheckpointSchemaVersion));
  if (header.value("fingerprint", "") != fingerprint)
    Refuse(path,
           "/fingerprint: the checkpoint is of another spec, model, seed, option or piezotune "
           "version than this "
           "run; resume with the same inputs, or remove it to start over");
  if (header.value("ranks", 0) != ranks)
    Refuse(path, "/ranks: the checkpoint was written by a run on " + header["ranks"].dump() +
                     " MPI rank(s), this one has " + std::to_string(ranks) + "; resume on as many");
  // Records up to the first one that is cut short or malformed (a kill mid-write).
  std::string kept = c->Header() + "\n";
  std::size_t count = 0;
  while (std::getline(lines, line)) {
    if (lines.eof()) break;  // no newline after it: cut short
    try {
      const nlohmann::json record = nlohmann::json::parse(line);
      const auto task = record.at("task").get<std::size_t>();
      RecordedBatch batch{record.at("points").get<std::uint64_t>(), {}};
      for (const nlohmann::json& e : record.at("evaluations"))
        batch.evaluations.push_back(EvaluationFromJson(e));
      if (c->recorded_.size() <= task) c->recorded_.resize(task + 1);
      c->recorded_[task].push_back(std::move(batch));
    } catch (const std::exception&) {
      break;
    }
    kept += line + "\n";
    ++count;
  }
  if (RankZeroValue(count) != count)
    Refuse(path, "the ranks read different checkpoints (is the folder shared by every node?)");
  WriteFileAtomically(path, kept);
  c->Open(true);
  return c;
}

std::size_t TuneCheckpoint::recorded_batches() const {
  std::size_t n = 0;
  for (const auto& task : recorded_) n += task.size();
  return n;
}

void TuneCheckpoint::Record(std::size_t task, const RecordedBatch& batch) {
  if (!writer_) return;
  const std::string line = RecordLine(task, batch);
  std::lock_guard<std::mutex> lock(mutex_);
  if (!out_.is_open()) Open(false);
  out_ << line << '\n';
  out_.flush();
  if (!out_) Refuse(path_, "cannot write the checkpoint");
}

void TuneCheckpoint::Remove() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!writer_ || !out_.is_open()) return;
  out_.close();
  std::error_code ignored;
  std::filesystem::remove(path_, ignored);
}

}  // namespace piezotune
