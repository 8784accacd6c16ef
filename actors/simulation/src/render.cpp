#include "foresight/sim/render.hpp"

#include "foresight/common/atomic_file.hpp"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace foresight::sim {

namespace {
/// Encodes by the path's extension and writes whole or not at all (a failure names the file).
void write_image(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> bytes;
  const std::string ext = std::filesystem::path(path).extension().string();
  if (!cv::imencode(ext.empty() ? ".png" : ext, img, bytes)) throw std::runtime_error("cannot encode image '" + path + "'");
  write_file_atomic(path, bytes.data(), bytes.size());
}
}  // namespace
namespace {

cv::Point to_pixel(const View& view, Vec2 p) {
  // x to the right, y downwards as in highway-env's viewer
  return {static_cast<int>(std::lround((p.x - view.center.x) * view.pixels_per_metre + view.width / 2.0)),
          static_cast<int>(std::lround((p.y - view.center.y) * view.pixels_per_metre + view.height / 2.0))};
}

void draw_lane(cv::Mat& img, const View& view, const Lane& lane) {
  const double step = 2.0;  // [m]
  const int n = std::max(2, static_cast<int>(lane.length / step) + 1);
  const double visible = (view.width + view.height) / view.pixels_per_metre;
  for (int side = 0; side < 2; ++side) {
    const LineType type = lane.line_types[side];
    if (type == LineType::kNone) continue;
    const double r = (side == 0 ? -0.5 : 0.5) * lane.width;
    for (int k = 0; k + 1 < n; ++k) {
      const double s0 = lane.length * k / (n - 1), s1 = lane.length * (k + 1) / (n - 1);
      if (type == LineType::kStriped && (k % 3) == 2) continue;
      const Vec2 a = lane.position(s0, r), b = lane.position(s1, r);
      if ((a - view.center).norm() > visible) continue;
      cv::line(img, to_pixel(view, a), to_pixel(view, b), cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
    }
  }
}

}  // namespace

void render_top_down(const Road& road, const View& view, std::vector<unsigned char>* bgr,
                     const std::vector<std::string>& caption) {
  bgr->assign(static_cast<size_t>(view.width) * view.height * 3, 0);
  cv::Mat img(view.height, view.width, CV_8UC3, bgr->data());
  img.setTo(cv::Scalar(100, 100, 100));
  const auto& net = road.network();
  for (int l = 0; l < net.lane_count(); ++l) draw_lane(img, view, net.lane_at(l));
  auto draw = [&](const Vehicle& v) {
    cv::Scalar colour(200, 100, 50);  // HV blue (BGR)
    if (v.kind == VehicleKind::kControlled) colour = cv::Scalar(80, 200, 50);
    if (v.is_mission) colour = cv::Scalar(0, 220, 240);
    if (v.kind == VehicleKind::kObstacle) colour = cv::Scalar(160, 160, 160);
    if (v.crashed) colour = cv::Scalar(40, 40, 230);
    const auto corners = rectangle_corners(v.position, v.length, v.width, v.heading);
    cv::Point pts[4];
    for (int k = 0; k < 4; ++k) pts[k] = to_pixel(view, corners[k]);
    cv::fillConvexPoly(img, pts, 4, colour, cv::LINE_AA);
    cv::polylines(img, std::vector<cv::Point>(pts, pts + 4), true, cv::Scalar(20, 20, 20), 1, cv::LINE_AA);
  };
  for (const auto& o : road.objects()) draw(o);
  for (const auto& v : road.vehicles()) draw(v);
  int y = 16;
  for (const auto& line : caption) {
    cv::putText(img, line, {6, y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    y += 16;
  }
}

void write_png(const std::string& path, const std::vector<unsigned char>& bgr, int width, int height) {
  cv::Mat img(height, width, CV_8UC3, const_cast<unsigned char*>(bgr.data()));
  write_image(path, img);
}

std::vector<unsigned char> velocity_map_picture(const float* vm, int channels, int width, int height, int scale) {
  const int W = width * scale, H = height * scale;
  std::vector<unsigned char> out(static_cast<size_t>(W) * H * 3, 0);
  // BGR colour per layer: road white, AV green, HV blue, mission yellow
  const double colours[4][3] = {{255, 255, 255}, {60, 220, 60}, {255, 120, 40}, {0, 230, 255}};
  const size_t plane = static_cast<size_t>(width) * height;
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      double bgr[3] = {0, 0, 0};
      for (int l = 0; l < channels; ++l) {
        const double v = std::min(1.0, std::max(0.0, static_cast<double>(vm[l * plane + r * width + c])));
        const auto& col = colours[channels == 1 ? 0 : l];
        for (int k = 0; k < 3; ++k) bgr[k] = std::max(bgr[k], v * col[k]);
      }
      for (int dy = 0; dy < scale; ++dy) {
        for (int dx = 0; dx < scale; ++dx) {
          unsigned char* p = &out[(static_cast<size_t>(r * scale + dy) * W + c * scale + dx) * 3];
          for (int k = 0; k < 3; ++k) p[k] = static_cast<unsigned char>(bgr[k]);
        }
      }
    }
  }
  return out;
}

void write_plane_png(const std::string& path, const float* plane, int width, int height, int scale) {
  cv::Mat img(height, width, CV_32F, const_cast<float*>(plane));
  cv::Mat grey;
  img.convertTo(grey, CV_8U, 255.0);
  cv::Mat big;
  cv::resize(grey, big, cv::Size(width * scale, height * scale), 0, 0, cv::INTER_NEAREST);
  write_image(path, big);
}

void paste(std::vector<unsigned char>* dst, int dst_width, int dst_height, const std::vector<unsigned char>& src,
           int src_width, int src_height, int x0, int y0) {
  for (int r = -1; r <= src_height; ++r) {
    for (int c = -1; c <= src_width; ++c) {
      const int y = y0 + r, x = x0 + c;
      if (x < 0 || y < 0 || x >= dst_width || y >= dst_height) continue;
      unsigned char* p = &(*dst)[(static_cast<size_t>(y) * dst_width + x) * 3];
      const bool border = r < 0 || c < 0 || r == src_height || c == src_width;
      for (int k = 0; k < 3; ++k) {
        p[k] = border ? 255 : src[(static_cast<size_t>(r) * src_width + c) * 3 + k];
      }
    }
  }
}

struct VideoWriter::Impl {
  cv::VideoWriter writer;
  int width, height;
  std::string path, tmp;
  bool finished = false;
};

VideoWriter::VideoWriter(const std::string& path, int width, int height, double fps) : impl_(new Impl) {
  impl_->width = width;
  impl_->height = height;
  impl_->path = path;
  impl_->tmp = temporary_beside(path);  // same extension: OpenCV picks the container by it
  const bool mp4 = path.size() > 4 && path.substr(path.size() - 4) == ".mp4";
  const int fourcc = mp4 ? cv::VideoWriter::fourcc('m', 'p', '4', 'v') : cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  if (!impl_->writer.open(impl_->tmp, fourcc, fps, cv::Size(width, height))) {
    std::remove(impl_->tmp.c_str());
    throw std::runtime_error("cannot open video file '" + path + "' for writing (use .avi or .mp4, in a writable folder)");
  }
}

VideoWriter::~VideoWriter() {
  if (impl_->finished) return;
  impl_->writer.release();
  std::remove(impl_->tmp.c_str());  // not finished: no partial video under the real name
}

void VideoWriter::finish() {
  impl_->writer.release();
  impl_->finished = true;
  // OpenCV reports no write error: read the file back (a full disk leaves it short or empty)
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(impl_->tmp, ec);
  cv::VideoCapture check;
  const bool readable = !ec && bytes > 0 && check.open(impl_->tmp);
  const double counted = readable ? check.get(cv::CAP_PROP_FRAME_COUNT) : 0;
  check.release();
  if (!readable || (frames_ > 0 && static_cast<int>(std::lround(counted)) != frames_)) {
    std::remove(impl_->tmp.c_str());
    throw std::runtime_error("cannot write video '" + impl_->path + "': " + std::to_string(frames_) +
                             " frames written, the file holds " + (readable ? std::to_string(std::lround(counted)) : std::string("none readable")) +
                             " (" + (ec ? std::string("missing") : std::to_string(bytes) + " bytes") + "; is the disk full?)");
  }
  commit_temporary(impl_->tmp, impl_->path);
}

void VideoWriter::write(const std::vector<unsigned char>& bgr) {
  cv::Mat img(impl_->height, impl_->width, CV_8UC3, const_cast<unsigned char*>(bgr.data()));
  impl_->writer.write(img);
  ++frames_;
}

}  // namespace foresight::sim
