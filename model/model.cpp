#include "model/model.h"

#include <malloc.h>

#include <algorithm>
#include <cstdio>

namespace h2r::model {

void TuneAllocator() {
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
}

std::unique_ptr<Model> Model::Load(const std::string& path, std::string* error,
                                   const Lexicon::Paths& lexicon) {
  Checkpoint c;
  uint64_t sum = 0;
  if (!LoadCheckpoint(path, &c, &sum, error)) return nullptr;
  auto m = FromCheckpoint(std::move(c), std::make_unique<Lexicon>(lexicon));
  m->checksum_ = sum;
  return m;
}

std::unique_ptr<Model> Model::FromCheckpoint(Checkpoint checkpoint,
                                             std::unique_ptr<Lexicon> lexicon) {
  std::unique_ptr<Model> m(new Model());
  SerializeCheckpoint(checkpoint, &m->checksum_);
  m->checkpoint_ = std::move(checkpoint);
  m->lexicon_ = std::move(lexicon);
  if (m->lexicon_ != nullptr && m->lexicon_->vectors() != nullptr) {
    VocabularyNeighbours::Options options;
    options.known_end = KnownWordsEnd(m->checkpoint_.vocab, *m->lexicon_);
    m->neighbours_ = std::make_unique<VocabularyNeighbours>(
        m->lexicon_->vectors(), m->checkpoint_.vocab, options, m->lexicon_.get());
  }
  return m;
}

std::string Model::Version() const {
  char buf[40];
  std::snprintf(buf, sizeof buf, "h2r-at-v%u-%016llx", checkpoint_.format_version,
                static_cast<unsigned long long>(checksum_));
  return buf;
}

Encoding Model::Encode(std::string_view text) const {
  Encoding e;
  const InputCheck check = CheckInput(text, checkpoint_.vocab, lexicon_.get());
  e.status = check.status;
  e.detail = check.detail;
  if (check.status != Status::kOk) return e;
  MappedText mapped = MapToVocabulary(text, checkpoint_.vocab, lexicon_.get(), neighbours_.get());
  e.tokens = std::move(mapped.tokens);
  e.ids = std::move(mapped.ids);
  e.unknown_words = std::move(mapped.unknown);
  // A thing the robot has no word for: the reminder is about something it cannot find, and
  // guessing would move it on a misunderstanding.
  if (lexicon_ != nullptr) {
    for (const TokenMapping& u : e.unknown_words) {
      if (u.mapped_to == checkpoint_.vocab.Words()[Vocabulary::kUnk] &&
          lexicon_->NamesAnArtifact(u.word)) {
        e.status = Status::kLowConfidence;
        e.detail = "the reminder names \"" + u.word + "\", a thing I have no word for";
        return e;
      }
    }
  }
  TextCache<float> cache;
  TextForward(checkpoint_.arch, checkpoint_.params, e.ids, &cache);
  e.question.assign(cache.question.data(), cache.question.data() + cache.question.size());
  return e;
}

RegionFeatures Model::Features(const uint8_t* rgb, int width, int height) const {
  RegionFeatures f;
  const Architecture& a = checkpoint_.arch;
  if (rgb == nullptr || width < 1 || height < 1 || width > 16384 || height > 16384) {
    f.status = Status::kNoImage;
    f.detail = "frame is " + std::to_string(width) + "x" + std::to_string(height) +
               (rgb == nullptr ? " with no pixels" : "");
    return f;
  }
  Mat<float> image;
  PrepareImage(rgb, width, height, a.input_height, a.input_width, &image);
  ImageCache<float> cache;
  ImageForward(a, checkpoint_.params, image, &cache);
  f.grid_cols = a.GridCols();
  f.grid_rows = a.GridRows();
  f.dim = a.hidden_dim;
  f.values.assign(cache.regions.data(), cache.regions.data() + cache.regions.size());
  return f;
}

Fusion Model::Fuse(const Encoding& e, const RegionFeatures& f) const {
  Fusion out;
  const Architecture& a = checkpoint_.arch;
  out.grid_cols = a.GridCols();
  out.grid_rows = a.GridRows();
  if (e.status != Status::kOk) {
    out.status = e.status;
    out.detail = "reminder: " + e.detail;
    return out;
  }
  if (f.status != Status::kOk) {
    out.status = f.status;
    out.detail = "frame: " + f.detail;
    return out;
  }
  if (static_cast<int>(e.question.size()) != a.hidden_dim) {
    out.status = Status::kUpstreamError;
    out.detail = "question vector has " + std::to_string(e.question.size()) +
                 " values, this model expects " + std::to_string(a.hidden_dim);
    return out;
  }
  if (f.grid_cols != a.GridCols() || f.grid_rows != a.GridRows() || f.dim != a.hidden_dim ||
      f.values.size() != static_cast<size_t>(a.GridCells()) * a.hidden_dim) {
    out.status = Status::kUpstreamError;
    out.detail = "region features are " + std::to_string(f.grid_cols) + "x" +
                 std::to_string(f.grid_rows) + "x" + std::to_string(f.dim) +
                 ", this model expects " + std::to_string(a.GridCols()) + "x" +
                 std::to_string(a.GridRows()) + "x" + std::to_string(a.hidden_dim);
    return out;
  }
  const RowVec<float> q = Eigen::Map<const RowVec<float>>(e.question.data(), a.hidden_dim);
  const Mat<float> regions =
      Eigen::Map<const Mat<float>>(f.values.data(), a.GridCells(), a.hidden_dim);
  FuseCache<float> c;
  FuseForward(checkpoint_.params, q, regions, 0.0, 0, &c);
  auto copy = [](const RowVec<float>& v) { return std::vector<float>(v.data(), v.data() + v.size()); };
  out.attention1 = copy(c.a1.p);
  out.attention2 = copy(c.a2.p);
  out.target_attention = copy(c.a3.p);
  Eigen::Index peak = 0;
  c.a2.p.maxCoeff(&peak);
  out.peak_cell = static_cast<uint32_t>(peak);
  out.mistake_probs = copy(c.mistake_p);
  out.correction_probs = copy(c.kind_p);
  out.argument_probs = copy(c.arg_p);
  out.fused = copy(c.fused);
  return out;
}

std::vector<RankedChoice> RankCorrections(const Fusion& f, int top_k) {
  std::vector<RankedChoice> out;
  if (f.status != Status::kOk || f.correction_probs.size() != kNumCorrectionKinds ||
      f.argument_probs.size() != kNumArguments) {
    return out;
  }
  for (int k = 0; k < kNumCorrectionKinds; ++k) {
    const auto kind = static_cast<CorrectionKind>(k);
    // P(argument | kind): the argument head renormalised over the arguments the kind takes.
    double norm = 0;
    for (int arg = 0; arg < kNumArguments; ++arg) {
      if (ArgumentFits(kind, arg)) norm += f.argument_probs[static_cast<size_t>(arg)];
    }
    for (int arg = 0; arg < kNumArguments; ++arg) {
      if (!ArgumentFits(kind, arg)) continue;
      RankedChoice r;
      r.correction.kind = kind;
      ApplyArgument(arg, &r.correction);
      r.argument = arg;
      r.cell = f.peak_cell;
      const double p_arg = norm > 0 ? f.argument_probs[static_cast<size_t>(arg)] / norm : 0.0;
      r.probability = f.correction_probs[static_cast<size_t>(k)] * p_arg;
      out.push_back(r);
    }
  }
  std::stable_sort(out.begin(), out.end(), [](const RankedChoice& a, const RankedChoice& b) {
    return a.probability > b.probability;
  });
  if (top_k >= 0 && static_cast<int>(out.size()) > top_k) out.resize(static_cast<size_t>(top_k));
  return out;
}

}  // namespace h2r::model
