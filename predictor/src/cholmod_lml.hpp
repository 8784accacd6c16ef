// Internal: the CHOLMOD backend of MultiSeriesLml (keeps cholmod.h out of the public headers).
#pragma once

#include "foresight/predictor/gp_fit.hpp"

namespace foresight::predictor {

std::unique_ptr<MultiSeriesLml> make_cholmod_lml(const std::vector<Series>& series, const GpOptions& options);

}  // namespace foresight::predictor
