// Top-down rendering of a road for videos and debugging (OpenCV, kept out of this header).
// Colours: AVs green, HVs blue, the mission vehicle yellow, crashed vehicles red, obstacles grey.
#pragma once

#include "foresight/sim/road.hpp"

#include <memory>
#include <string>
#include <vector>

namespace foresight::sim {

struct View {
  Vec2 center;                 ///< world point at the image centre [m]
  double pixels_per_metre = 4;
  int width = 800, height = 300;
};

/// Draws lanes and vehicles into a BGR image of view.width x view.height (3 bytes per pixel).
void render_top_down(const Road& road, const View& view, std::vector<unsigned char>* bgr,
                     const std::vector<std::string>& caption = {});

/// Writes a BGR image as PNG; throws std::runtime_error on failure.
void write_png(const std::string& path, const std::vector<unsigned char>& bgr, int width, int height);

/// Writes frames to a video file (.avi with MJPG, .mp4 with mp4v).
class VideoWriter {
 public:
  VideoWriter(const std::string& path, int width, int height, double fps);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;
  void write(const std::vector<unsigned char>& bgr);
  int frames() const { return frames_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int frames_ = 0;
};

}  // namespace foresight::sim
