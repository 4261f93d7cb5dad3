// h2r-language-encoder: tokenizer, embeddings and LSTM on the bus.
#include <iostream>

#include "bus/cli.h"
#include "bus/service_host.h"
#include "encoder_core.h"
#include "model_flag.h"

int main(int argc, char** argv) {
  using namespace h2r;
  CLI::App app{"h2r-language-encoder: encodes the human's reminder with the model's LSTM.\n"
               "Reads Reminder; writes ReminderEncoding."};
  bus::CommonFlags flags;
  bus::AddCommonFlags(app, flags);
  std::string model_path = DefaultModelPath();
  app.add_option("--model", model_path, "model checkpoint, or 'none' (default: " +
                                            DefaultModelPath() + ")");
  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;
  std::string error;
  auto file = bus::ConfigFile::Load(flags.config, &error);
  if (!file || !file->Get("model", &model_path, &error) || !file->Finish(&error)) {
    std::cerr << "h2r-language-encoder: " << error << "\n";
    return bus::kExitUsage;
  }
  std::unique_ptr<model::Model> model;
  if (!LoadModelFlag(model_path, &model, &error)) {
    std::cerr << "h2r-language-encoder: " << error << "\n";
    return bus::kExitUsage;
  }
  auto host = bus::ServiceHost::Create("h2r-language-encoder", flags.domain, &error);
  if (!host) {
    std::cerr << "h2r-language-encoder: " << error << "\n";
    return bus::kExitFailure;
  }
  encoder::EncoderCore core(model.get(), "h2r-language-encoder@" + bus::SoftwareVersion());
  bus::Bus& bus = host->bus();
  bus.Advertise<ReminderEncoding>();
  bus.Subscribe<Reminder>([&](const Reminder& r) { bus.Publish(core.Encode(r)); });
  return host->Run(std::chrono::milliseconds(100));
}
