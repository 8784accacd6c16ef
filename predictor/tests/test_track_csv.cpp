// Track CSV parsing: the accepted format and a clear "FILE:LINE: problem" for each kind of bad input.
#include "foresight/predictor/track.hpp"

#include <gtest/gtest.h>

#include <sstream>

using namespace foresight::predictor;

namespace {

std::string error_of(const std::string& text) {
  std::istringstream in(text);
  try {
    parse_track_csv(in, "track.csv");
  } catch (const TrackError& e) {
    return e.what();
  }
  return "";
}

const char* kGood = "t,x,y,v,psi\n0,0,0,10,0\n0.1,1,0,10,0\n0.2,2,0,10,0\n";

}  // namespace

TEST(TrackCsv, parsesAWellFormedTrack) {
  std::istringstream in(std::string(kGood) + "\n");
  const Track t = parse_track_csv(in, "track.csv");
  ASSERT_EQ(t.size(), 3u);
  EXPECT_DOUBLE_EQ(t[2].x, 2.0);
  EXPECT_NEAR(sampling_interval(t), 0.1, 1e-15);
}

TEST(TrackCsv, writesWhatItReads) {
  std::istringstream in(kGood);
  const Track t = parse_track_csv(in, "a");
  std::ostringstream out;
  write_track_csv(out, t);
  std::istringstream back(out.str());
  const Track u = parse_track_csv(back, "b");
  ASSERT_EQ(u.size(), t.size());
  EXPECT_DOUBLE_EQ(u[1].t, t[1].t);
}

TEST(TrackCsv, namesTheFileLineAndProblem) {
  EXPECT_NE(error_of("t,x,y,v\n0,0,0,1\n").find("track.csv:1: header must be 't,x,y,v,psi'"), std::string::npos);
  EXPECT_NE(error_of("t,x,y,v\n").find("missing column(s) psi"), std::string::npos);
  EXPECT_NE(error_of("t,x,y,v,psi,a\n").find("unexpected column(s) 'a'"), std::string::npos);
  EXPECT_NE(error_of("t,x,v,y,psi\n").find("out of order"), std::string::npos);
  EXPECT_NE(error_of("t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,1\n").find("track.csv:3: expected 5 cells"), std::string::npos);
  EXPECT_NE(error_of("t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,1,0,7\n").find("track.csv:3: expected 5 cells"),
            std::string::npos);
  EXPECT_NE(error_of("t,x,y,v,psi\n0,0,0,1,0\n0.1,0,abc,1,0\n0.2,0,0,1,0\n").find("track.csv:3: column y: 'abc' is not a number"),
            std::string::npos);
  EXPECT_NE(error_of("t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,nan,0\n0.2,0,0,1,0\n").find("track.csv:3: column v: 'nan' is not finite"),
            std::string::npos);
  EXPECT_NE(error_of("t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,1,inf\n0.2,0,0,1,0\n").find("not finite"), std::string::npos);
  EXPECT_NE(error_of("t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,1,0\n").find("needs at least 3 data rows, got 2"),
            std::string::npos);
  EXPECT_NE(error_of("t,x,y,v,psi\n0,0,0,1,0\n0.1,0,0,1,0\n0.25,0,0,1,0\n0.35,0,0,1,0\n").find("track.csv:4: non-uniform sampling"),
            std::string::npos);
  EXPECT_NE(error_of("t,x,y,v,psi\n0,0,0,1,0\n0,0,0,1,0\n0,0,0,1,0\n").find("does not increase"), std::string::npos);
  EXPECT_NE(error_of("").find("empty file"), std::string::npos);
  EXPECT_NE(error_of("t,x,y,v,psi\n0,0,0,1,0\n0.1,,0,1,0\n0.2,0,0,1,0\n").find("column x: '' is not a number"),
            std::string::npos);
}

TEST(TrackCsv, acceptsRoundOffWithinTheUniformTolerance) {
  std::istringstream in("t,x,y,v,psi\n0,0,0,1,0\n0.1000000001,0,0,1,0\n0.2,0,0,1,0\n");
  EXPECT_NO_THROW(parse_track_csv(in, "a"));
}

TEST(TrackCsv, horizonTimesFollowTheSamplingInterval) {
  std::istringstream in(kGood);
  const Track t = parse_track_csv(in, "a");
  const std::vector<double> h = horizon_times(t, 0.45);
  ASSERT_EQ(h.size(), 4u);
  EXPECT_NEAR(h[0], 0.3, 1e-12);
  EXPECT_NEAR(h[3], 0.6, 1e-12);
  EXPECT_EQ(horizon_times(t, 0.4).size(), 4u);  // an exact multiple is included
  EXPECT_THROW(horizon_times(t, 0.0), std::invalid_argument);
  EXPECT_THROW(horizon_times(t, -1.0), std::invalid_argument);
  EXPECT_THROW(horizon_times(t, 0.05), std::invalid_argument);
  // a track sampled every 1e-9 s: 3600 s is 3.6e12 intervals, beyond int (tests/fuzz/fuzz_track_csv, UBSan)
  std::istringstream tiny("t,x,y,v,psi\n0,0,0,0,0\n1e-9,0,0,0,0\n2e-9,0,0,0,0\n");
  EXPECT_THROW(horizon_times(parse_track_csv(tiny, "b"), 3600.0), std::invalid_argument);
}
