#include "perception/train/trainer.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <random>

#include "perception/train/cma_net.h"

namespace cranio::perception::train {
namespace {

// A trial's normalised frames with chunk − 1 zero frames in front (the time before the run).
struct PaddedTrial {
  torch::Tensor frames;  // [chunk − 1 + cycles, dim]
  std::vector<uint8_t> labels;
};

std::vector<PaddedTrial> pad(const std::vector<Trial>& trials, const Normalization& norm,
                             int chunk) {
  std::vector<PaddedTrial> out;
  for (const auto& t : trials) {
    const int64_t n = static_cast<int64_t>(t.cycles()), dim = t.dim;
    auto x = torch::zeros({n + chunk - 1, dim});
    auto acc = x.accessor<float, 2>();
    for (int64_t k = 0; k < n; ++k)
      for (int64_t i = 0; i < dim; ++i)
        acc[k + chunk - 1][i] =
            (t.frame(static_cast<size_t>(k))[i] - norm.mean[static_cast<size_t>(i)]) /
            norm.std[static_cast<size_t>(i)];
    out.push_back({x, t.labels});
  }
  return out;
}

struct Sample {
  uint32_t trial, cycle;
};

struct Batch {
  torch::Tensor force, sound, prior, labels;
};

Batch gather(const std::vector<PaddedTrial>& data, const std::vector<Sample>& samples, size_t from,
             size_t to, int chunk, const FeatureConfig& f) {
  std::vector<torch::Tensor> xs;
  std::vector<int64_t> ys;
  for (size_t i = from; i < to; ++i) {
    const auto& s = samples[i];
    xs.push_back(data[s.trial].frames.narrow(0, s.cycle, chunk));  // ends at the sample's cycle
    ys.push_back(data[s.trial].labels[s.cycle]);
  }
  auto x = torch::stack(xs);
  return {x.narrow(2, 0, f.force_dim()), x.narrow(2, f.force_dim(), f.sound_dim()),
          x.narrow(2, f.force_dim() + f.sound_dim(), f.prior_dim()), torch::tensor(ys)};
}

std::vector<Sample> samples_of(const std::vector<Trial>& trials, const TrainOptions& o) {
  std::vector<Sample> s;
  for (size_t t = 0; t < trials.size(); ++t) {
    const Trial& trial = trials[t];
    for (size_t k = 0; k < trial.cycles(); ++k) {
      const double time = trial.decision_time_s(k);
      const double bt = trial.onset_s[kBreak];
      if (o.keep_after_breakthrough_s >= 0 && bt >= 0 && time > bt + o.keep_after_breakthrough_s)
        break;
      bool dense = false;
      for (double onset : trial.onset_s)
        dense |= onset >= 0 && std::abs(time - onset) <= o.dense_near_onset_s;
      if (dense || k % static_cast<size_t>(std::max(1, o.stride)) == 0)
        s.push_back({static_cast<uint32_t>(t), static_cast<uint32_t>(k)});
    }
  }
  return s;
}

}  // namespace

void export_tensors(CmaNet& net, ModelFile* m) {
  m->tensors.clear();
  auto put = [&](const std::string& name, const torch::Tensor& value) {
    if (value.scalar_type() != torch::kFloat) return;  // BatchNorm's step counter
    auto c = value.detach().contiguous();
    Tensor t;
    t.shape.assign(c.sizes().begin(), c.sizes().end());
    t.data.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
    m->tensors[name] = std::move(t);
  };
  for (const auto& p : net->named_parameters()) put(p.key(), p.value());
  for (const auto& b : net->named_buffers()) put(b.key(), b.value());
}

void import_tensors(const ModelFile& m, CmaNet& net) {
  torch::NoGradGuard no_grad;
  auto take = [&](const std::string& name, torch::Tensor& value) {
    if (value.scalar_type() != torch::kFloat) return;
    const auto it = m.tensors.find(name);
    if (it == m.tensors.end())
      throw std::invalid_argument("initial model has no tensor '" + name + "'");
    const std::vector<int64_t> shape(value.sizes().begin(), value.sizes().end());
    if (it->second.shape != shape)
      throw std::invalid_argument("initial model's tensor '" + name + "' has another shape");
    value.copy_(
        torch::from_blob(const_cast<float*>(it->second.data.data()), value.sizes(), torch::kFloat));
  };
  for (auto& p : net->named_parameters()) take(p.key(), p.value());
  for (auto& b : net->named_buffers()) take(b.key(), b.value());
}

namespace {

Normalization normalization_of(const ModelFile& m) {
  Normalization n;
  n.mean = m.meta.at("normalization").at("mean").get<std::vector<float>>();
  n.std = m.meta.at("normalization").at("std").get<std::vector<float>>();
  return n;
}

void draw_progress(int epoch, int epochs, size_t done, size_t total, double loss, double val_acc) {
  const int width = 24;
  const int filled = total ? static_cast<int>(width * done / total) : width;
  std::fprintf(stderr, "\repoch %d/%d [%s%s] loss %.4f  val acc %s   ", epoch, epochs,
               std::string(static_cast<size_t>(filled), '#').c_str(),
               std::string(static_cast<size_t>(width - filled), '.').c_str(), loss,
               val_acc < 0 ? "  -  " : (std::to_string(val_acc * 100).substr(0, 5) + " %").c_str());
  std::fflush(stderr);
}

}  // namespace

TrainResult train_network(const NetConfig& net_config, const FeatureConfig& features,
                          const std::vector<Trial>& train_trials,
                          const std::vector<Trial>& val_trials, const TrainOptions& o) {
  if (train_trials.empty()) throw std::invalid_argument("no training trials");
  if (val_trials.empty()) throw std::invalid_argument("no validation trials");
  torch::manual_seed(o.seed);
  if (o.threads > 0) torch::set_num_threads(o.threads);
  const int chunk = net_config.chunk();
  if (o.init && (o.init->meta.value("net", nlohmann::json()) != net_config.to_json() ||
                 o.init->meta.value("features", nlohmann::json()) != features.to_json()))
    throw std::invalid_argument(
        "the initial model's network or features differ from this training's");
  const Normalization norm = o.init ? normalization_of(*o.init) : fit_normalization(train_trials);
  const auto train_data = pad(train_trials, norm, chunk), val_data = pad(val_trials, norm, chunk);
  auto train_samples = samples_of(train_trials, o);
  const auto val_samples = samples_of(val_trials, o);

  std::array<double, kNumStates> count{};
  for (const auto& s : train_samples) count[train_data[s.trial].labels[s.cycle]] += 1;
  std::vector<float> weights;
  for (double c : count)
    weights.push_back(static_cast<float>(
        std::clamp(c > 0 ? double(train_samples.size()) / (kNumStates * c) : 1.0, 0.1, 10.0)));
  weights[kCort2] *= static_cast<float>(o.inner_cortical_weight);
  const auto class_weights = torch::tensor(weights);

  CmaNet net(net_config, features.force_dim(), features.sound_dim(), features.prior_dim());
  if (o.init) import_tensors(*o.init, net);
  torch::optim::AdamW optimizer(
      net->parameters(), torch::optim::AdamWOptions(o.learning_rate).weight_decay(o.weight_decay));
  TrainResult result;
  result.model.meta = {
      {"kind", "cma"},
      {"net", net_config.to_json()},
      {"features", features.to_json()},
      {"feature_names", feature_names(features)},
      {"normalization", norm.to_json()},
      {"classes", {"air", "outer_cortical", "cancellous", "inner_cortical", "breakthrough"}},
      {"class_weights", weights}};
  std::mt19937_64 rng(o.seed);
  double best_val = std::numeric_limits<double>::infinity();
  int since_best = 0;
  {
    torch::NoGradGuard no_grad;
    net->eval();
    const auto b = gather(train_data, train_samples, 0,
                          std::min<size_t>(train_samples.size(), size_t(o.batch)), chunk, features);
    result.initial_loss =
        torch::nn::functional::cross_entropy(
            net(b.force, b.sound, b.prior), b.labels,
            torch::nn::functional::CrossEntropyFuncOptions().weight(class_weights))
            .item<double>();
  }
  double last_val_acc = -1;
  for (int epoch = 1; epoch <= o.epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    std::shuffle(train_samples.begin(), train_samples.end(), rng);
    size_t batches = (train_samples.size() + size_t(o.batch) - 1) / size_t(o.batch);
    if (o.max_batches_per_epoch > 0) batches = std::min(batches, size_t(o.max_batches_per_epoch));
    net->train();
    double loss_sum = 0;
    for (size_t bi = 0; bi < batches; ++bi) {
      const size_t from = bi * size_t(o.batch),
                   to = std::min(train_samples.size(), from + size_t(o.batch));
      const auto b = gather(train_data, train_samples, from, to, chunk, features);
      optimizer.zero_grad();
      auto loss = torch::nn::functional::cross_entropy(
          net(b.force, b.sound, b.prior), b.labels,
          torch::nn::functional::CrossEntropyFuncOptions().weight(class_weights));
      loss.backward();
      torch::nn::utils::clip_grad_norm_(net->parameters(), 1.0);
      optimizer.step();
      loss_sum += loss.item<double>();
      if (o.progress && (bi % 8 == 0 || bi + 1 == batches))
        draw_progress(epoch, o.epochs, bi + 1, batches, loss_sum / double(bi + 1), last_val_acc);
    }
    EpochRecord rec;
    rec.train_loss = loss_sum / double(std::max<size_t>(1, batches));
    {
      torch::NoGradGuard no_grad;
      net->eval();
      double val_loss = 0;
      int64_t correct = 0;
      for (size_t from = 0; from < val_samples.size(); from += 512) {
        const size_t to = std::min(val_samples.size(), from + 512);
        const auto b = gather(val_data, val_samples, from, to, chunk, features);
        const auto logits = net(b.force, b.sound, b.prior);
        val_loss +=
            torch::nn::functional::cross_entropy(logits, b.labels,
                                                 torch::nn::functional::CrossEntropyFuncOptions()
                                                     .weight(class_weights)
                                                     .reduction(torch::kSum))
                .item<double>();
        correct += logits.argmax(1).eq(b.labels).sum().item<int64_t>();
      }
      rec.val_loss = val_loss / double(val_samples.size());
      rec.val_accuracy = double(correct) / double(val_samples.size());
    }
    rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    result.epochs.push_back(rec);
    last_val_acc = rec.val_accuracy;
    if (o.progress) {
      draw_progress(epoch, o.epochs, batches, batches, rec.train_loss, rec.val_accuracy);
      std::fprintf(stderr, " val loss %.4f  %.0f s\n", rec.val_loss, rec.seconds);
    }
    ModelFile snapshot;
    const bool better = rec.val_loss < best_val;
    if (better || !o.checkpoint_dir.empty()) {
      snapshot.meta = result.model.meta;
      snapshot.meta["training"] = {
          {"epoch", epoch}, {"val_loss", rec.val_loss}, {"val_accuracy", rec.val_accuracy}};
      export_tensors(net, &snapshot);
    }
    if (!o.checkpoint_dir.empty()) {
      std::filesystem::create_directories(o.checkpoint_dir);
      write_model(o.checkpoint_dir / ("epoch-" + std::to_string(epoch) + ".cpm"), snapshot);
    }
    if (better) {
      best_val = rec.val_loss;
      result.best_epoch = epoch;
      result.model.tensors = std::move(snapshot.tensors);
      since_best = 0;
    } else if (++since_best >= o.patience) {
      if (o.progress)
        std::fprintf(stderr, "early stop: no better validation loss for %d epochs\n", o.patience);
      break;
    } else {
      // Plateau: halve the step size.
      for (auto& group : optimizer.param_groups())
        static_cast<torch::optim::AdamWOptions&>(group.options())
            .lr(static_cast<torch::optim::AdamWOptions&>(group.options()).lr() * 0.5);
    }
  }
  nlohmann::json history = nlohmann::json::array();
  for (const auto& e : result.epochs)
    history.push_back({{"train_loss", e.train_loss},
                       {"val_loss", e.val_loss},
                       {"val_accuracy", e.val_accuracy},
                       {"seconds", e.seconds}});
  result.model.meta["training"] = {{"best_epoch", result.best_epoch},
                                   {"epochs", history},
                                   {"initial_loss", result.initial_loss},
                                   {"seed", o.seed},
                                   {"batch", o.batch},
                                   {"learning_rate", o.learning_rate},
                                   {"stride", o.stride},
                                   {"inner_cortical_weight", o.inner_cortical_weight},
                                   {"dense_near_onset_s", o.dense_near_onset_s},
                                   {"keep_after_breakthrough_s", o.keep_after_breakthrough_s},
                                   {"train_trials", train_trials.size()},
                                   {"val_trials", val_trials.size()},
                                   {"train_samples", train_samples.size()}};
  return result;
}

}  // namespace cranio::perception::train
