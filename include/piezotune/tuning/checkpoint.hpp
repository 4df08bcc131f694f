#pragma once
// tune's checkpoint: what a tune has evaluated, so that `tune --resume` ends with the table
// an uninterrupted run writes, byte for byte (docs/scale-out.md, "Resume").
//
// Every search of the tuner is a deterministic function of the evaluations it is given
// (its starts and draws come from the spec's seed), so the checkpoint records the
// evaluations and a resumed run replays them: each column's searches ask for the same
// points in the same order and get the recorded answers without a simulation, until the
// record ends; from there on everything is simulated as before. The analyses between the
// rounds (the whole set at the gains, the box search) are simulated again; they are a
// small part of the work.
//
// The file is JSON lines: a header {"schema": "piezotune.checkpoint", "version": 1,
// "fingerprint": hex, "ranks": n} and then one line per evaluated batch, {"task": t,
// "points": hash of the batch's decision vectors, "evaluations": [[fields], ...]}, each
// field exactly (doubles by their bits), written and flushed as the batch ends, by rank 0
// only. A line cut short by a kill is not a record: reading stops there. So the file is
// always a valid checkpoint of the batches it holds, whenever the process dies.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "piezotune/tuning/objective.hpp"
#include "piezotune/tuning/spec_file.hpp"

namespace piezotune {

inline constexpr const char* kCheckpointSchema = "piezotune.checkpoint";
inline constexpr int kCheckpointSchemaVersion = 1;

// One evaluated batch of a column task.
struct RecordedBatch {
  std::uint64_t points_hash = 0;  // PointsHash of the batch's decision vectors
  std::vector<Evaluation> evaluations;
};

// FNV-1a over the decision vectors' bits: a replayed batch must be asked for the same points.
std::uint64_t PointsHash(const std::vector<std::vector<double>>& points);

// What a checkpoint must have been written for: the spec as tune runs it (SpecToJson,
// with the seed and the variant search), the model's and the baseline's SHA-256 and the
// toolkit version, hashed.
std::string CheckpointFingerprint(const TuningSpec& spec, const std::string& model_sha256);

class TuneCheckpoint {
 public:
  // A new checkpoint at `path`, replacing none: throws InputError if the file exists. The
  // file is made with the first batch recorded.
  static std::unique_ptr<TuneCheckpoint> Create(const std::filesystem::path& path,
                                                const std::string& fingerprint, int ranks);
  // The checkpoint at `path`, for --resume: throws InputError (one line naming the file)
  // if it is missing, not a checkpoint, or from another fingerprint (spec, model, seed,
  // toolkit version) or rank count. The records are kept for Replay; the file is
  // rewritten without a torn last line and then appended to.
  static std::unique_ptr<TuneCheckpoint> Resume(const std::filesystem::path& path,
                                                const std::string& fingerprint, int ranks);
  ~TuneCheckpoint();

  // The recorded batches of each task (tasks are numbered variant * columns + column).
  const std::vector<std::vector<RecordedBatch>>& recorded() const { return recorded_; }
  std::size_t recorded_batches() const;
  // Appends one batch (serialised; called from the columns' threads).
  void Record(std::size_t task, const RecordedBatch& batch);
  // The tune ended with its table written: the checkpoint is removed.
  void Remove();
  const std::filesystem::path& path() const { return path_; }

 private:
  TuneCheckpoint(std::filesystem::path path, std::string fingerprint, int ranks);
  void Open(bool append);
  std::string Header() const;

  std::filesystem::path path_;
  std::string fingerprint_;
  int ranks_;
  std::vector<std::vector<RecordedBatch>> recorded_;
  std::mutex mutex_;
  std::ofstream out_;
  bool writer_ = false;  // rank 0
};

}  // namespace piezotune
