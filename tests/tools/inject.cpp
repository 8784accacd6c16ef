// foresight-inject: publishes deliberately malformed transition batches, for the fault tests:
// wrong frame size, NaN reward, action out of range, wrong frame dimensions.
#include "foresight/common/dds.hpp"
#include "foresight/common/process.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>

#include <cmath>
#include <cstdio>

using namespace foresight;
using namespace eprosima::fastdds::dds;

int main(int argc, char** argv) {
  try {
    Options opt(argc, argv, {"--kind", "--count", "--channels", "--height", "--width", "--wait"});
    const std::string kind = opt.get("--kind", "wrong-size");
    const long count = opt.integer("--count", 1, 1, 1000000);
    const int c = static_cast<int>(opt.integer("--channels", 4, 1, 64));
    const int h = static_cast<int>(opt.integer("--height", 32, 1, 4096));
    const int w = static_cast<int>(opt.integer("--width", 128, 1, 4096));
    const double wait = opt.number("--wait", 10, 0, 600);
    if (kind != "wrong-size" && kind != "nan" && kind != "bad-action" && kind != "wrong-dims") {
      throw std::invalid_argument("--kind must be wrong-size, nan, bad-action or wrong-dims");
    }
    net::Participant p("foresight-inject");
    DataWriter* wr = p.writer(p.topic(net::kTransitionsTopic, new msg::TransitionBatchPubSubType()), "transitions_writer");
    const double t0 = monotonic_seconds();
    PublicationMatchedStatus st;
    do {
      wr->get_publication_matched_status(st);
      if (st.current_count > 0) break;
      usleep(20000);
    } while (monotonic_seconds() - t0 < wait);
    if (st.current_count == 0) throw std::runtime_error("no learner matched within --wait seconds");
    msg::TransitionBatch b;
    b.actor(4000);
    b.channels(static_cast<uint16_t>(kind == "wrong-dims" ? c + 1 : c));
    b.height(static_cast<uint16_t>(h));
    b.width(static_cast<uint16_t>(w));
    for (long k = 0; k < count; ++k) {
      msg::AgentStep s;
      s.stream(42);
      s.t(static_cast<uint32_t>(k));
      s.action(kind == "bad-action" ? 17 : 1);
      s.reward(kind == "nan" ? std::nanf("") : 0.5f);
      s.frame().assign(static_cast<size_t>(c) * h * w + (kind == "wrong-size" ? 7 : 0), 10);
      b.steps().push_back(s);
    }
    b.sequence_number(0);
    wr->write(&b);
    wr->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
    std::printf("injected %ld malformed step(s) of kind %s\n", count, kind.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "foresight-inject: error: %s\n", e.what());
    return 1;
  }
}
