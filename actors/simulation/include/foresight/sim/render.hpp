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

/// Colour picture of a VelocityMap ([C][H][W] floats, C = 4 layers or 1 summed), each pixel
/// upscaled to scale x scale: road white, AVs green, HVs blue, mission vehicle yellow, brightness
/// = value. Returns BGR bytes of (width*scale) x (height*scale).
std::vector<unsigned char> velocity_map_picture(const float* vm, int channels, int width, int height, int scale);
/// Grey PNG of one plane (value 0..1 -> 0..255), upscaled.
void write_plane_png(const std::string& path, const float* plane, int width, int height, int scale);
/// Pastes a BGR picture into a larger BGR image at (x0, y0), with a one-pixel white frame.
void paste(std::vector<unsigned char>* dst, int dst_width, int dst_height, const std::vector<unsigned char>& src,
           int src_width, int src_height, int x0, int y0);

/// Writes frames to a video file (.avi with MJPG, .mp4 with mp4v).
/// Writes to a temporary beside the path; finish() puts the whole video in place.
class VideoWriter {
 public:
  VideoWriter(const std::string& path, int width, int height, double fps);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;
  void write(const std::vector<unsigned char>& bgr);
  /// Closes the video, reads it back and renames it into place; throws std::runtime_error naming
  /// the file if it does not hold every frame (a full disk). Destroyed unfinished: no file.
  void finish();
  int frames() const { return frames_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int frames_ = 0;
};

}  // namespace foresight::sim
