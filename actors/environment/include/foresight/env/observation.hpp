// What each AV sees: the VelocityMap (VM), an ego-centred raster rotated to the ego heading whose
// pixels carry relative longitudinal speed, and the kinematic matrix K of the ego and its nearest
// vehicles. Both are computed from a Road without allocation once the buffers are sized.
//
// VM frame: column = c0 + u * ppm, row = r0 + w * ppm, with u the distance ahead of the ego along
// its heading and w = (-sin psi, cos psi) . (p - p_ego) the lateral offset (highway-env's y axis
// for psi = 0, i.e. to the ego's right on the usual top-down picture). c0 = width * behind,
// r0 = height / 2. Vehicles are their oriented 5 x 2 m footprint with value
// lmap(v_long - v_ego, [speed_min, speed_max] -> [0, 1]) clipped to [0, 1], where v_long is the
// vehicle's speed projected on the ego heading. Lane markings are 1 in the road layer.
#pragma once

#include "foresight/common/config.hpp"
#include "foresight/sim/road.hpp"

#include <string>
#include <vector>

namespace foresight::env {

enum Layer { kRoadLayer = 0, kAvLayer = 1, kHvLayer = 2, kMissionLayer = 3, kLayerCount = 4 };

struct ObservationConfig {
  std::string preset = "fast";  ///< paper | fast (the values below are the preset's)
  int width = 128;              ///< longitudinal pixels
  int height = 32;              ///< lateral pixels
  double pixels_per_metre = 1.0;
  double behind = 0.5;          ///< fraction of the raster behind the ego
  double speed_min = -20, speed_max = 20;  ///< relative speed range mapped to [0, 1] [m/s]
  bool summed = false;          ///< one channel (sum of the layers, as the authors' code) or four
  double perception_range = 100;  ///< [m]
  bool cooperative = true;      ///< AVs share what they see
  int neighbours = 8;           ///< rows of K after the ego's
  double k_position_scale = 100;  ///< [m] K's x and y are divided by it
  double history_seconds = 2;   ///< VM/K history window [s]
  double kinematic_rate = 5;    ///< [Hz] sampling of the kinematic history kept for the predictor

  int channels() const { return summed ? 1 : kLayerCount; }
  size_t frame_floats() const { return static_cast<size_t>(channels()) * width * height; }
  /// The largest value a VM pixel can take: 1 per layer (markings are 1, speeds are mapped to
  /// [0, 1]); summed layers add up to kLayerCount. The frame codec's value_max.
  double frame_value_max() const { return summed ? static_cast<double>(kLayerCount) : 1.0; }
  static constexpr int kColumns = 5;  ///< K columns: presence, x, y, v, psi
  int k_rows() const { return 1 + neighbours; }
};

/// Preset defaults: paper = 500 x 64 px at 2 px/m (250 m x 32 m), fast = 128 x 32 px at 1 px/m.
ObservationConfig observation_preset(const std::string& name);
/// Reads an "observation" section: {"preset": ..., and any key above to override it}.
ObservationConfig read_observation_config(ConfigSection section);

/// Which vehicles (list indices) agent `ego` perceives: within perception_range of the ego or,
/// with cooperative perception, of any AV. `visible` is resized to vehicle_count().
void perceived_vehicles(const sim::Road& road, const ObservationConfig& cfg, int ego, const std::vector<int>& av_indices,
                        std::vector<unsigned char>* visible);

/// Renders the VM of vehicle `ego` into `out` (frame_floats() floats, layout [C][H][W]).
void render_velocity_map(const sim::Road& road, const ObservationConfig& cfg, int ego,
                         const std::vector<unsigned char>& visible, float* out);

/// Fills K (k_rows() x kColumns floats, row-major): row 0 the ego, then the nearest perceived
/// vehicles by distance; padding rows are all zero (presence 0). x, y in the ego frame divided by
/// k_position_scale, v = speed / 40 m/s, psi = wrap(psi - psi_ego) / pi (k_row). With `row_ids`
/// (k_rows() ints) it also writes each row's vehicle id, -1 for a padding row.
void kinematic_matrix(const sim::Road& road, const ObservationConfig& cfg, int ego,
                      const std::vector<unsigned char>& visible, float* out, int* row_ids = nullptr);

/// One row of K (kColumns floats): a vehicle at `position` [m] with `speed` [m/s] and `heading`
/// [rad] seen by an ego at `ego_position` [m] heading `ego_heading` [rad], all in world
/// coordinates: presence 1, x and y in the ego frame / k_position_scale, v / 40 m/s,
/// wrap(heading - ego_heading) / pi. The formula kinematic_matrix uses for every row (the ego's
/// own row is [1, 0, 0, v / 40, 0]).
void k_row(const ObservationConfig& cfg, Vec2 ego_position, double ego_heading, Vec2 position, double speed,
           double heading, float* out);

/// Relative-speed pixel value of a vehicle for an ego (the lmap above, clipped).
float velocity_value(const ObservationConfig& cfg, const sim::Vehicle& ego, const sim::Vehicle& other);

}  // namespace foresight::env
