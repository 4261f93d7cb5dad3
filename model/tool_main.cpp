// h2r-model: the model's own developer tool (the lead's `h2r dataset/train/eval` call the same
// library functions).
//   h2r-model synth --out DIR [--count N] [--seed S]     synthetic dataset
//   h2r-model train --data DIR [--data DIR2 ...] --out MODEL [--seed S] [--epochs E]
//                   [--threads T] [--hidden H ...]
//   h2r-model eval  --model MODEL --data DIR [--split test]
#include <CLI/CLI.hpp>
#include <iostream>

#include "model/synthetic.h"
#include "model/train.h"

int main(int argc, char** argv) {
  using namespace h2r::model;
  CLI::App app{"H2R-AT model developer tool"};
  app.require_subcommand(1);
  std::string out_dir, data, model_path, split = "test";
  SyntheticOptions so;
  TrainOptions to;
  auto* synth = app.add_subcommand("synth", "write a synthetic dataset");
  synth->add_option("--out", out_dir, "dataset directory")->required();
  synth->add_option("--count", so.count, "samples");
  synth->add_option("--seed", so.seed, "seed");
  auto* train = app.add_subcommand("train", "train a model from scratch");
  std::vector<std::string> train_data;
  train->add_option("--data", train_data, "dataset directory; repeat to train on several")
      ->required();
  train->add_option("--out", model_path, "model file")->required();
  train->add_option("--seed", to.seed, "seed");
  std::string val_dir;
  train->add_option("--val", val_dir, "validation dataset, scored after every epoch");
  train->add_option("--val-limit", to.val_limit, "validation samples scored per epoch");
  train->add_option("--epochs", to.epochs, "epochs");
  train->add_option("--threads", to.threads, "threads");
  train->add_option("--batch", to.batch_size, "minibatch size");
  train->add_option("--lr", to.learning_rate, "learning rate");
  train->add_option("--attention1-weight", to.loss.attention1, "attention-1 supervision weight");
  train->add_option("--attention2-weight", to.loss.attention2, "attention-2 supervision weight");
  train->add_option("--target-weight", to.loss.target, "target-layer supervision weight");
  train->add_option("--target-layer", to.arch.target_layer,
                    "1: a target attention layer; 2: with a bilinear match; 0: none")
      ->check(CLI::Range(0, 2));
  train->add_option("--word-dropout", to.word_dropout, "token -> <unk> probability");
  train->add_option("--dropout", to.dropout, "dropout on the fused vector");
  train->add_option("--embed", to.arch.embed_dim, "word embedding size");
  train->add_option("--hidden", to.arch.hidden_dim, "LSTM state = region feature size");
  train->add_option("--attention-dim", to.arch.attention_dim, "attention layer size");
  train->add_option("--conv1", to.arch.conv1_channels, "conv1 channels");
  train->add_option("--conv2", to.arch.conv2_channels, "conv2 channels");
  int input_size = to.arch.input_height;
  train->add_option("--input", input_size, "network input size (square)");
  train->add_option("--conv1-stride", to.arch.conv1_stride, "conv1 stride (1 or 2)");
  auto* eval = app.add_subcommand("eval", "score a model on a dataset split");
  eval->add_option("--model", model_path, "model file")->required();
  eval->add_option("--data", data, "dataset directory")->required();
  eval->add_option("--split", split, "split: train, val, test or all");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (synth->parsed()) {
    std::string error;
    auto w = DatasetWriter::Open(out_dir, {so.width, so.height}, &error);
    if (w == nullptr) {
      std::cerr << "h2r-model synth: " << error << "\n";
      return 2;
    }
    for (const Sample& s : GenerateSynthetic(so)) {
      if (!w->Add(s, &error)) {
        std::cerr << "h2r-model synth: " << error << "\n";
        return 1;
      }
    }
    if (!w->Close(&error)) {
      std::cerr << "h2r-model synth: " << error << "\n";
      return 1;
    }
    std::cerr << "wrote " << w->Count() << " samples to " << out_dir << "\n";
    return 0;
  }
  if (train->parsed()) {
    to.arch.input_height = to.arch.input_width = input_size;
    return TrainMain(train_data, model_path, to, std::cout, std::cerr, val_dir);
  }
  return EvalMain(model_path, data, split, std::cout, std::cerr);
}
