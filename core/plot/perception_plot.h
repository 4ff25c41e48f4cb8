// SVG figures for cranio-eval: a confusion matrix (paper Fig. confusion_matrices) and one
// trial's posterior over time with the ABF belief and the truth (Fig. online_prediction).
#pragma once

#include <string>

#include "perception/evaluate.h"

namespace cranio::plot {

std::string confusion_svg(const perception::Scores& scores, const std::string& title);
std::string posterior_svg(const perception::Trial& trial, const perception::TrialRun& run,
                          const std::string& title);

}  // namespace cranio::plot
