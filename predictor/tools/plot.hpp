// foresight-predict's plots are drawn by the tree's one plotting library (common/plot.hpp); this
// name keeps the commands' `plot::` calls as they are.
#pragma once

#include "foresight/common/plot.hpp"

namespace foresight::predictor {
namespace plot = foresight::plot;
}  // namespace foresight::predictor
