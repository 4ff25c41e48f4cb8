#include "perception/net_config.h"

#include <algorithm>
#include <stdexcept>

namespace cranio::perception {

std::string to_string(Modalities m) {
  switch (m) {
    case Modalities::kFused:
      return "fused";
    case Modalities::kForce:
      return "force";
    case Modalities::kSound:
      return "sound";
  }
  return "?";
}

Modalities modalities_from_string(const std::string& s) {
  if (s == "fused") return Modalities::kFused;
  if (s == "force") return Modalities::kForce;
  if (s == "sound") return Modalities::kSound;
  throw std::invalid_argument("modalities must be 'fused', 'force' or 'sound', not '" + s + "'");
}

int NetConfig::history() const {
  int force = 0;
  for (int i = 0; i < tcn_levels; ++i) force += 2 * (tcn_kernel - 1) * (1 << i);
  const int sound = sound_layers * (sound_kernel - 1) + (se_window - 1);
  const int prior = trend_kernel;  // (trend_kernel − 1) taps + the first difference
  return std::max({has_force() ? force : 0, has_sound() ? sound : 0, prior});
}

nlohmann::json NetConfig::to_json() const {
  return {{"modalities", to_string(modalities)},
          {"window", window},
          {"d_model", d_model},
          {"heads", heads},
          {"ffn", ffn},
          {"tcn_levels", tcn_levels},
          {"tcn_kernel", tcn_kernel},
          {"sound_layers", sound_layers},
          {"sound_kernel", sound_kernel},
          {"se_reduction", se_reduction},
          {"se_window", se_window},
          {"prior_hidden", prior_hidden},
          {"trend_kernel", trend_kernel},
          {"transformer_layers", transformer_layers},
          {"td_kernel", td_kernel},
          {"dropout", dropout}};
}

NetConfig NetConfig::from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("net config must be a JSON object");
  NetConfig c;
  for (const auto& [key, value] : j.items()) {
    auto as_int = [&](int& field, int lo, int hi) {
      if (!value.is_number_integer() || value.get<int>() < lo || value.get<int>() > hi)
        throw std::invalid_argument("net." + key + " must be an integer in [" + std::to_string(lo) +
                                    ", " + std::to_string(hi) + "]");
      field = value.get<int>();
    };
    if (key == "modalities") {
      if (!value.is_string()) throw std::invalid_argument("net.modalities must be a string");
      c.modalities = modalities_from_string(value.get<std::string>());
    } else if (key == "window")
      as_int(c.window, 1, 1024);
    else if (key == "d_model")
      as_int(c.d_model, 4, 1024);
    else if (key == "heads")
      as_int(c.heads, 1, 64);
    else if (key == "ffn")
      as_int(c.ffn, 1, 4096);
    else if (key == "tcn_levels")
      as_int(c.tcn_levels, 1, 10);
    else if (key == "tcn_kernel")
      as_int(c.tcn_kernel, 1, 15);
    else if (key == "sound_layers")
      as_int(c.sound_layers, 1, 8);
    else if (key == "sound_kernel")
      as_int(c.sound_kernel, 1, 15);
    else if (key == "se_reduction")
      as_int(c.se_reduction, 1, 64);
    else if (key == "se_window")
      as_int(c.se_window, 1, 256);
    else if (key == "prior_hidden")
      as_int(c.prior_hidden, 1, 1024);
    else if (key == "trend_kernel")
      as_int(c.trend_kernel, 1, 31);
    else if (key == "transformer_layers")
      as_int(c.transformer_layers, 1, 8);
    else if (key == "td_kernel")
      as_int(c.td_kernel, 1, 15);
    else if (key == "dropout") {
      if (!value.is_number() || value.get<double>() < 0 || value.get<double>() >= 1)
        throw std::invalid_argument("net.dropout must be a number in [0, 1)");
      c.dropout = value.get<double>();
    } else {
      throw std::invalid_argument("net." + key + " is not a network setting");
    }
  }
  if (c.d_model % c.heads != 0)
    throw std::invalid_argument("net.d_model must be a multiple of net.heads");
  if (c.d_model / c.se_reduction < 1)
    throw std::invalid_argument("net.se_reduction is larger than net.d_model");
  return c;
}

}  // namespace cranio::perception
