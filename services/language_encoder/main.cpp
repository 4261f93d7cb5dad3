// h2r-language-encoder: tokenizer, embeddings and LSTM on the bus (or a bag of words fitted to
// the LSTM: --encoder bow).
#include <cstdio>
#include <iostream>

#include "bus/cli.h"
#include "bus/service_host.h"
#include "encoder_core.h"
#include "model/model_flag.h"

int main(int argc, char** argv) {
  using namespace h2r;
  CLI::App app{"h2r-language-encoder: encodes the human's reminder with the model's LSTM, or\n"
               "with a bag of words fitted to the LSTM's question vectors (--encoder bow).\n"
               "Reads Reminder; writes ReminderEncoding."};
  bus::CommonFlags flags;
  bus::AddCommonFlags(app, flags);
  std::string model_path = DefaultModelPath();
  app.add_option("--model", model_path, "model checkpoint, or 'none' (default: " +
                                            DefaultModelPath() + ")");
  std::string kind = "lstm";
  app.add_option("--encoder", kind, "lstm: the model's LSTM; bow: a bag of words fitted at "
                                    "start-up to the LSTM on generated reminders")
      ->check(CLI::IsMember({"lstm", "bow"}));
  encoder::BowFitOptions fit;
  app.add_option("--bow-layouts", fit.layouts, "bow: scenes per scenario to fit on")
      ->check(CLI::Range(1, 100000));
  app.add_option("--bow-seed", fit.seed, "bow: seed of the fit's scenes and writers");
  bool fit_only = false;
  app.add_flag("--fit-only", fit_only, "bow: fit, print how well it matches the LSTM, exit");
  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;
  std::string error;
  auto file = bus::ConfigFile::Load(flags.config, &error);
  if (!file || !file->Get("model", &model_path, &error) || !file->Get("encoder", &kind, &error) ||
      !file->Get("bow_layouts", &fit.layouts, &error) ||
      !file->Get("bow_seed", &fit.seed, &error) || !file->Finish(&error)) {
    std::cerr << "h2r-language-encoder: " << error << "\n";
    return bus::kExitUsage;
  }
  if (kind != "lstm" && kind != "bow") {
    std::cerr << "h2r-language-encoder: encoder must be lstm or bow, not '" << kind << "'\n";
    return bus::kExitUsage;
  }
  std::unique_ptr<model::Model> model;
  if (!LoadModelFlag(model_path, &model, &error)) {
    std::cerr << "h2r-language-encoder: " << error << "\n";
    return bus::kExitUsage;
  }
  if (model != nullptr && model->lexicon() != nullptr) {
    // What unknown words can be mapped with (docs/word-vectors.md): said once, so that a
    // missing dictionary or vector file is not silent.
    std::cerr << "h2r-language-encoder: " << model->lexicon()->Describe() << "\n";
  }
  std::unique_ptr<encoder::BowEncoder> bow;
  std::string version = "h2r-language-encoder@" + bus::SoftwareVersion();
  if (kind == "bow") {
    if (!model) {
      std::cerr << "h2r-language-encoder: --encoder bow needs a model to fit to\n";
      return bus::kExitUsage;
    }
    encoder::BowFitReport report;
    bow = encoder::BowEncoder::Fit(*model, fit, &report, &error);
    if (!bow) {
      std::cerr << "h2r-language-encoder: bag of words: " << error << "\n";
      return bus::kExitFailure;
    }
    std::fprintf(stderr,
                 "h2r-language-encoder: bag of words %s: %d features fitted on %d reminders in "
                 "%.1f s; R^2 to the LSTM %.3f (fit), %.3f (held-out families, %d reminders), "
                 "cosine %.3f\n",
                 bow->Version().c_str(), report.features, report.samples, report.seconds,
                 report.r2_fit, report.r2_held_out, report.held_out, report.cosine_held_out);
    version += "+bow";
    if (fit_only) return bus::kExitOk;
  } else if (fit_only) {
    std::cerr << "h2r-language-encoder: --fit-only needs --encoder bow\n";
    return bus::kExitUsage;
  }
  auto host = bus::ServiceHost::Create("h2r-language-encoder", flags.domain, &error);
  if (!host) {
    std::cerr << "h2r-language-encoder: " << error << "\n";
    return bus::kExitFailure;
  }
  encoder::EncoderCore core(model.get(), version, bow.get());
  bus::Bus& bus = host->bus();
  bus.Advertise<ReminderEncoding>();
  bus.Subscribe<Reminder>([&](const Reminder& r) { bus.Publish(core.Encode(r)); });
  return host->Run(std::chrono::milliseconds(100));
}
