#include "model/train.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

namespace h2r::model {
namespace {

using Clock = std::chrono::steady_clock;

// Cells on the model grid, normalised to a distribution (empty: no label).
std::vector<float> CellMask(const std::vector<uint32_t>& cells_in, const Sample& s,
                            const Architecture& a) {
  const auto cells = RemapCells(cells_in, s.grid_cols, s.grid_rows, a.GridCols(), a.GridRows());
  std::vector<float> mask;
  if (cells.empty()) return mask;
  mask.assign(static_cast<size_t>(a.GridCells()), 0.0f);
  for (uint32_t c : cells) mask[c] = 1.0f / static_cast<float>(cells.size());
  return mask;
}

uint64_t Mix(uint64_t a, uint64_t b) {
  // splitmix64 of a combined key: per-sample dropout seeds.
  uint64_t z = a * 0x9E3779B97F4A7C15ULL + b + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

struct Example {
  std::vector<int> ids;
  const LabelledFrame* frame = nullptr;
  SampleLabels labels;
};

// Runs `work(shard)` for shards 0..kShards-1 on up to `threads` threads.
template <typename F>
void RunShards(int threads, F&& work) {
  const int n = std::max(1, std::min(threads, kShards));
  if (n == 1) {
    for (int s = 0; s < kShards; ++s) work(s);
    return;
  }
  std::vector<std::thread> pool;
  for (int t = 1; t < n; ++t) {
    pool.emplace_back([&, t] {
      for (int s = t; s < kShards; s += n) work(s);
    });
  }
  for (int s = 0; s < kShards; s += n) work(s);
  for (auto& th : pool) th.join();
}

std::string Duration(double seconds) {
  char buf[32];
  const int s = static_cast<int>(seconds + 0.5);
  std::snprintf(buf, sizeof buf, "%dm%02ds", s / 60, s % 60);
  return buf;
}

}  // namespace

std::string Metrics::ToJson(const std::string& extra) const {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "{\"samples\":%d,\"attention_accuracy\":%.4f,\"mistake_type_accuracy\":%.4f,"
                "\"correction_accuracy\":%.4f,\"mean_top_probability\":%.4f,"
                "\"expected_calibration_error\":%.4f,\"rejected_fraction\":%.4f,"
                "\"target_accuracy\":%.4f",
                samples, attention_accuracy, mistake_type_accuracy, correction_accuracy,
                mean_top_probability, expected_calibration_error, rejected_fraction,
                target_accuracy);
  std::string s = buf;
  s += ",\"by_case\":{";
  bool first = true;
  for (const auto& [name, c] : by_case) {
    std::snprintf(buf, sizeof buf,
                  "%s\"%s\":{\"samples\":%d,\"attention_accuracy\":%.4f,\"correction_accuracy\":%.4f,"
                  "\"target_accuracy\":%.4f}",
                  first ? "" : ",", name.c_str(), c.samples, c.attention_accuracy,
                  c.correction_accuracy, c.target_accuracy);
    s += buf;
    first = false;
  }
  s += "}";
  if (!extra.empty()) s += "," + extra;
  return s + "}";
}

Metrics Evaluate(const Model& model, const std::vector<LabelledFrame>& frames, int threads,
                 std::vector<SampleOutcome>* outcomes) {
  struct Score {
    int has_focus = 0, attention_ok = 0, mistake_ok = 0, correction_ok = 0, rejected = 0;
    int has_target = 0, target_ok = 0;
    double confidence = 0;
    int peak = -1, target_peak = -1;
  };
  std::vector<Score> scores(frames.size());
  const Architecture& a = model.arch();
  auto score = [&](size_t i) {
    const LabelledFrame& f = frames[i];
    const Sample& s = *f.sample;
    Score& sc = scores[i];
    const auto cells = RemapCells(s.focus_cells, s.grid_cols, s.grid_rows, a.GridCols(),
                                  a.GridRows());
    sc.has_focus = cells.empty() ? 0 : 1;
    const Encoding e = model.Encode(s.text);
    const Fusion fu = model.Fuse(e, model.Features(f.rgb, f.width, f.height));
    if (fu.status != Status::kOk) {
      sc.rejected = 1;
      return;
    }
    sc.peak = static_cast<int>(fu.peak_cell);
    const bool in_focus = std::find(cells.begin(), cells.end(), fu.peak_cell) != cells.end();
    if (!fu.target_attention.empty()) {
      sc.target_peak = static_cast<int>(
          std::max_element(fu.target_attention.begin(), fu.target_attention.end()) -
          fu.target_attention.begin());
    }
    const auto targets = RemapCells(s.target_cells, s.grid_cols, s.grid_rows, a.GridCols(),
                                    a.GridRows());
    if (!targets.empty() && sc.target_peak >= 0) {
      sc.has_target = 1;
      const auto peak = static_cast<uint32_t>(sc.target_peak);
      sc.target_ok = std::find(targets.begin(), targets.end(), peak) != targets.end() ? 1 : 0;
    }
    sc.attention_ok = in_focus ? 1 : 0;
    const auto mistake = std::max_element(fu.mistake_probs.begin(), fu.mistake_probs.end()) -
                         fu.mistake_probs.begin();
    sc.mistake_ok = mistake == static_cast<int>(s.mistake) ? 1 : 0;
    const auto ranked = RankCorrections(fu, 1);
    if (ranked.empty()) return;
    sc.confidence = ranked[0].probability;
    const bool kind_ok = ranked[0].correction.kind == s.correction.kind;
    const bool arg_ok = ranked[0].argument == ArgumentClass(s.correction);
    sc.correction_ok = kind_ok && arg_ok && (cells.empty() || in_focus) ? 1 : 0;
  };
  // Samples are independent: split the index range over threads.
  const int n = std::max(1, threads);
  std::vector<std::thread> pool;
  for (int t = 0; t < n; ++t) {
    pool.emplace_back([&, t] {
      for (size_t i = static_cast<size_t>(t); i < frames.size(); i += static_cast<size_t>(n)) {
        score(i);
      }
    });
  }
  for (auto& th : pool) th.join();
  if (outcomes != nullptr) {
    outcomes->clear();
    for (const Score& sc : scores) {
      SampleOutcome o;
      o.rejected = sc.rejected != 0;
      o.attention_ok = !sc.has_focus || sc.attention_ok;
      o.mistake_ok = sc.mistake_ok != 0;
      o.correction_ok = sc.correction_ok != 0;
      o.target_ok = !sc.has_target || sc.target_ok;
      o.peak_cell = sc.peak;
      o.target_peak_cell = sc.target_peak;
      o.top_probability = sc.confidence;
      outcomes->push_back(o);
    }
  }
  // Aggregate in index order.
  Metrics m;
  m.samples = static_cast<int>(frames.size());
  if (frames.empty()) return m;
  int focus = 0, att = 0, mis = 0, cor = 0, rej = 0, targets = 0, targets_ok = 0;
  double conf = 0;
  double bin_conf[10] = {0}, bin_acc[10] = {0};
  int bin_n[10] = {0};
  struct CaseCounts {
    int samples = 0, focus = 0, attention_ok = 0, correction_ok = 0, target = 0, target_ok = 0;
  };
  std::map<std::string, CaseCounts> cases;  // "kitchen/wrong_region" -> counts
  for (size_t i = 0; i < scores.size(); ++i) {
    const Score& sc = scores[i];
    CaseCounts& c = cases[std::string(Name(frames[i].sample->scenario)) + "/" +
                          std::string(Name(frames[i].sample->mistake))];
    ++c.samples;
    c.focus += sc.has_focus;
    c.attention_ok += sc.has_focus ? sc.attention_ok : 0;
    c.correction_ok += sc.correction_ok;
    c.target += sc.has_target;
    c.target_ok += sc.target_ok;
    targets += sc.has_target;
    targets_ok += sc.target_ok;
    focus += sc.has_focus;
    att += sc.has_focus ? sc.attention_ok : 0;
    mis += sc.mistake_ok;
    cor += sc.correction_ok;
    rej += sc.rejected;
    conf += sc.confidence;
    const int b = std::min(9, static_cast<int>(sc.confidence * 10));
    bin_conf[b] += sc.confidence;
    bin_acc[b] += sc.correction_ok;
    ++bin_n[b];
  }
  const double total = static_cast<double>(frames.size());
  m.attention_accuracy = focus > 0 ? att / double(focus) : 0.0;
  m.mistake_type_accuracy = mis / total;
  m.correction_accuracy = cor / total;
  m.mean_top_probability = conf / total;
  m.rejected_fraction = rej / total;
  m.target_accuracy = targets > 0 ? targets_ok / double(targets) : 0.0;
  for (int b = 0; b < 10; ++b) {
    if (bin_n[b] > 0) m.expected_calibration_error += std::abs(bin_acc[b] - bin_conf[b]) / total;
  }
  for (const auto& [name, c] : cases) {
    m.by_case[name] = {c.samples, c.focus > 0 ? double(c.attention_ok) / c.focus : 0.0,
                       double(c.correction_ok) / c.samples,
                       c.target > 0 ? double(c.target_ok) / c.target : 0.0};
  }
  return m;
}

Checkpoint Train(const std::vector<LabelledFrame>& train, const std::vector<LabelledFrame>& val,
                 const TrainOptions& o, std::ostream* progress) {
  TuneAllocator();
  // Vocabulary from the training text, then the architecture and initial weights.
  std::vector<std::string> texts;
  for (const auto& f : train) texts.push_back(f.sample->text);
  Checkpoint ck;
  ck.vocab = Vocabulary::Build(texts, o.min_word_count);
  ck.arch = o.arch;
  ck.arch.vocab_size = ck.vocab.Size();
  const Architecture& a = ck.arch;
  ck.params.Init(a, o.seed);
  // Labels and token ids once.
  std::vector<Example> examples(train.size());
  for (size_t i = 0; i < train.size(); ++i) {
    const Sample& s = *train[i].sample;
    Example& ex = examples[i];
    ex.ids = MapToVocabulary(s.text, ck.vocab, nullptr).ids;
    ex.frame = &train[i];
    ex.labels.mistake = static_cast<int>(s.mistake);
    ex.labels.kind = static_cast<int>(s.correction.kind);
    ex.labels.argument = ArgumentClass(s.correction);
    ex.labels.focus = CellMask(s.focus_cells, s, a);
    ex.labels.target = CellMask(s.target_cells, s, a);  // unused by a model without the layer
  }
  std::vector<LabelledFrame> val_subset(val.begin(),
                                        val.begin() + std::min<size_t>(val.size(), o.val_limit));
  // Adam state.
  Params<float> m1, m2;
  m1.Zeros(a);
  m2.Zeros(a);
  std::vector<Params<float>> shard_grads(kShards);
  std::vector<double> shard_loss(kShards);
  const int n = static_cast<int>(examples.size());
  const int batches = std::max(1, (n + o.batch_size - 1) / o.batch_size);
  const int total_steps = batches * o.epochs;
  std::vector<int> order(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) order[static_cast<size_t>(i)] = i;
  std::mt19937_64 shuffle_rng(Mix(o.seed, 0x5eed));
  const auto start = Clock::now();
  int step = 0;
  for (int epoch = 0; epoch < o.epochs && n > 0; ++epoch) {
    // Fisher-Yates with raw draws (portable across standard libraries).
    for (int i = n - 1; i > 0; --i) {
      std::swap(order[static_cast<size_t>(i)],
                order[static_cast<size_t>(shuffle_rng() % uint64_t(i + 1))]);
    }
    double epoch_loss = 0;
    int epoch_seen = 0;
    for (int b = 0; b < batches; ++b, ++step) {
      const int begin = b * o.batch_size, end = std::min(n, begin + o.batch_size);
      const int count = end - begin;
      // Each shard sums its samples' gradients in order.
      RunShards(o.threads, [&](int shard) {
        Params<float>& g = shard_grads[static_cast<size_t>(shard)];
        g.Zeros(a);
        double loss = 0;
        const int s0 = begin + count * shard / kShards, s1 = begin + count * (shard + 1) / kShards;
        TextCache<float> tc;
        ImageCache<float> ic;
        FuseCache<float> fc;
        Mat<float> image;
        std::vector<int> ids;
        for (int k = s0; k < s1; ++k) {
          const Example& ex = examples[static_cast<size_t>(order[static_cast<size_t>(k)])];
          PrepareImage(ex.frame->rgb, ex.frame->width, ex.frame->height, a.input_height,
                       a.input_width, &image);
          // Word dropout with a seeded per-sample draw (deterministic).
          const uint64_t sample_key = Mix(o.seed, uint64_t(step) * 4096 + uint64_t(k - begin));
          ids = ex.ids;
          if (o.word_dropout > 0) {
            std::mt19937_64 wrng(sample_key ^ 0x3D0D);
            for (int& id : ids) {
              if (double(wrng() >> 11) * (1.0 / 9007199254740992.0) < o.word_dropout) {
                id = Vocabulary::kUnk;
              }
            }
          }
          TextForward(a, ck.params, ids, &tc);
          ImageForward(a, ck.params, image, &ic);
          FuseForward(ck.params, tc.question, ic.regions, o.dropout, sample_key, &fc);
          loss += Backward(a, ck.params, tc, ic, fc, ex.labels, o.loss, &g);
        }
        shard_loss[static_cast<size_t>(shard)] = loss;
      });
      // Deterministic reduction: shard 0 + shard 1 + ... in order.
      Params<float>& grad = shard_grads[0];
      for (int s = 1; s < kShards; ++s) grad.Add(shard_grads[static_cast<size_t>(s)]);
      double batch_loss = 0;
      for (double l : shard_loss) batch_loss += l;
      grad.Scale(1.0f / static_cast<float>(count));
      const double norm = std::sqrt(grad.SquaredNorm());
      if (o.clip_norm > 0 && norm > o.clip_norm) grad.Scale(static_cast<float>(o.clip_norm / norm));
      // Learning rate: linear warm-up, then cosine decay.
      double lr = o.learning_rate;
      if (step < o.warmup_steps) {
        lr *= double(step + 1) / o.warmup_steps;
      } else {
        const double t = double(step - o.warmup_steps) / std::max(1, total_steps - o.warmup_steps);
        lr *= o.final_lr_fraction + (1 - o.final_lr_fraction) * 0.5 * (1 + std::cos(M_PI * t));
      }
      // Adam update, tensor by tensor.
      const double bc1 = 1 - std::pow(o.beta1, step + 1), bc2 = 1 - std::pow(o.beta2, step + 1);
      std::vector<Mat<float>*> gs, ms, vs;
      grad.ForEach([&](const char*, Mat<float>& t) { gs.push_back(&t); });
      m1.ForEach([&](const char*, Mat<float>& t) { ms.push_back(&t); });
      m2.ForEach([&](const char*, Mat<float>& t) { vs.push_back(&t); });
      size_t ti = 0;
      const float b1 = float(o.beta1), b2 = float(o.beta2);
      const float step_size = float(lr / bc1), inv_bc2 = float(1.0 / bc2), eps = float(o.adam_epsilon);
      ck.params.ForEach([&](const char*, Mat<float>& p) {
        auto g = gs[ti]->array();
        auto mm = ms[ti]->array();
        auto vv = vs[ti]->array();
        mm = b1 * mm + (1 - b1) * g;
        vv = b2 * vv + (1 - b2) * g.square();
        p.array() -= step_size * mm / ((vv * inv_bc2).sqrt() + eps);
        ++ti;
      });
      epoch_loss += batch_loss;
      epoch_seen += count;
      // Progress bar.
      if (progress != nullptr && o.progress && (b % 8 == 0 || b == batches - 1)) {
        const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
        const double done = double(step + 1) / total_steps;
        const int width = 24, filled = static_cast<int>(done * width);
        char line[200];
        std::snprintf(line, sizeof line, "\r[%2d/%d] %s%s %5.1f%% loss %.3f  %s elapsed, %s left ",
                      epoch + 1, o.epochs, std::string(filled, '#').c_str(),
                      std::string(width - filled, '.').c_str(), done * 100,
                      epoch_loss / std::max(1, epoch_seen), Duration(elapsed).c_str(),
                      Duration(elapsed / done * (1 - done)).c_str());
        *progress << line << std::flush;
      }
    }
    if (progress != nullptr && o.progress) {
      if (!val_subset.empty()) {
        const auto model = Model::FromCheckpoint(ck, nullptr);
        const Metrics mv = Evaluate(*model, val_subset, o.threads);
        char line[200];
        std::snprintf(line, sizeof line, "| val att %.3f mistake %.3f correction %.3f target %.3f",
                      mv.attention_accuracy, mv.mistake_type_accuracy, mv.correction_accuracy,
                      mv.target_accuracy);
        *progress << line;
      }
      *progress << "\n" << std::flush;
    }
  }
  std::ostringstream notes;
  notes << "trained on " << n << " samples, " << o.epochs << " epochs, batch " << o.batch_size
        << ", lr " << o.learning_rate << ", seed " << o.seed << ", "
        << Duration(std::chrono::duration<double>(Clock::now() - start).count());
  ck.notes = notes.str();
  return ck;
}

namespace {
struct LoadedData {
  std::unique_ptr<DatasetReader> reader;
  std::vector<uint8_t> frames;
  std::vector<LabelledFrame> Split(const std::string& split) const {
    std::vector<LabelledFrame> out;
    const size_t bytes = size_t(reader->FrameWidth()) * reader->FrameHeight() * 3;
    for (const Sample& s : reader->Samples()) {
      if (split != "all" && s.split != split) continue;
      out.push_back({&s, frames.data() + bytes * static_cast<size_t>(s.frame),
                     reader->FrameWidth(), reader->FrameHeight()});
    }
    return out;
  }
};
bool LoadData(const std::string& dir, LoadedData* d, std::string* error) {
  d->reader = DatasetReader::Open(dir, error);
  return d->reader != nullptr && d->reader->AllFrames(&d->frames, error);
}
}  // namespace

int TrainMain(const std::vector<std::string>& data_dirs, const std::string& out_path,
              const TrainOptions& o, std::ostream& out, std::ostream& err,
              const std::string& val_dir) {
  if (const std::string why = [&] {
        Architecture a = o.arch;
        a.vocab_size = 2;
        return a.Validate();
      }();
      !why.empty()) {
    err << "h2r train: architecture: " << why << "\n";
    return 2;
  }
  // Several datasets train as one, concatenated in the order given.
  std::vector<LoadedData> data(data_dirs.size());
  std::string error;
  std::vector<LabelledFrame> train, test, val;
  for (size_t i = 0; i < data_dirs.size(); ++i) {
    if (!LoadData(data_dirs[i], &data[i], &error)) {
      err << "h2r train: " << error << "\n";
      return 2;
    }
    for (auto [split, into] : {std::pair{"train", &train}, {"test", &test}, {"val", &val}}) {
      const auto part = data[i].Split(split);
      into->insert(into->end(), part.begin(), part.end());
    }
  }
  std::string sources;
  for (const std::string& d : data_dirs) sources += (sources.empty() ? "" : ", ") + d;
  LoadedData val_data;
  if (!val_dir.empty()) {
    if (!LoadData(val_dir, &val_data, &error)) {
      err << "h2r train: " << error << "\n";
      return 2;
    }
    val = val_data.Split("all");
  }
  if (train.empty()) {
    err << "h2r train: " << sources << ": no samples with split \"train\"\n";
    return 2;
  }
  err << "h2r train: " << train.size() << " train, " << val.size() << " val, " << test.size()
      << " test samples from " << sources << "\n";
  const Checkpoint ck = Train(train, val, o, &err);
  if (!SaveCheckpoint(out_path, ck, &error)) {
    err << "h2r train: " << error << "\n";
    return 1;
  }
  const auto model = Model::Load(out_path, &error);
  if (model == nullptr) {
    err << "h2r train: reloading the saved model failed: " << error << "\n";
    return 1;
  }
  const Metrics mv = Evaluate(*model, val, o.threads);
  const Metrics mt = Evaluate(*model, test, o.threads);
  out << "{\"model\":\"" << model->Version() << "\",\"val\":" << mv.ToJson()
      << ",\"test\":" << mt.ToJson() << "}\n";
  return 0;
}

int EvalMain(const std::string& model_path, const std::string& data_dir, const std::string& split,
             std::ostream& out, std::ostream& err, const std::string& misses_path) {
  std::string error;
  const auto model = Model::Load(model_path, &error);
  if (model == nullptr) {
    err << "h2r eval: " << error << "\n";
    return 2;
  }
  LoadedData data;
  if (!LoadData(data_dir, &data, &error)) {
    err << "h2r eval: " << error << "\n";
    return 2;
  }
  const auto frames = data.Split(split);
  if (frames.empty()) {
    err << "h2r eval: " << data_dir << ": no samples with split \"" << split << "\"\n";
    return 2;
  }
  // Opened before the work, so that a path that cannot be written fails at once.
  std::ofstream f;
  if (!misses_path.empty()) {
    f.open(misses_path);
    if (!f) {
      err << "h2r eval: cannot write " << misses_path << "\n";
      return 1;
    }
  }
  std::vector<SampleOutcome> outcomes;
  const Metrics m = Evaluate(*model, frames, 2, misses_path.empty() ? nullptr : &outcomes);
  if (!misses_path.empty()) {
    for (size_t i = 0; i < outcomes.size(); ++i) {
      const SampleOutcome& o = outcomes[i];
      if (o.AllOk()) continue;
      const Sample& s = *frames[i].sample;
      nlohmann::json failed = nlohmann::json::array();
      if (o.rejected) failed.push_back("rejected");
      if (!o.attention_ok) failed.push_back("attention");
      if (!o.mistake_ok) failed.push_back("mistake");
      if (!o.correction_ok) failed.push_back("correction");
      if (!o.target_ok) failed.push_back("target");
      const nlohmann::json line = {
          {"id", s.id}, {"scenario", Name(s.scenario)}, {"mistake", Name(s.mistake)},
          {"family", s.family}, {"text", s.text}, {"failed", failed},
          {"peak_cell", o.peak_cell}, {"focus_cells", s.focus_cells},
          {"target_peak_cell", o.target_peak_cell}, {"target_cells", s.target_cells},
          {"top_probability", o.top_probability}};
      f << line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    }
    if (!f) {
      err << "h2r eval: cannot write " << misses_path << "\n";
      return 1;
    }
  }
  out << m.ToJson("\"split\":\"" + split + "\",\"model\":\"" + model->Version() + "\"") << "\n";
  return 0;
}

}  // namespace h2r::model
