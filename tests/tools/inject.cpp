// foresight-inject: publishes deliberately malformed transition batches, for the fault tests:
// wrong frame size, NaN reward, action out of range, wrong frame dimensions.
#include "foresight/common/cli.hpp"
#include "foresight/common/dds.hpp"
#include "foresight/common/process.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>

#include <cmath>
#include <cstdio>

using namespace foresight;
using namespace eprosima::fastdds::dds;

int main(int argc, char** argv) {
  CLI::App app{"Publishes deliberately malformed transition batches for the learner's fault tests.", "foresight-inject"};
  std::string kind = "wrong-size";
  long count = 1;
  int c = 4, h = 32, w = 128;
  double wait = 10;
  cli::add_choice(app, "--kind", kind, {"wrong-size", "nan", "bad-action", "wrong-dims"}, "what is wrong");
  cli::add_integer(app, "--count", count, 1, 1000000, "malformed steps in the batch");
  cli::add_integer(app, "--channels", c, 1, 64, "VM channels of the frames");
  cli::add_integer(app, "--height", h, 1, 4096, "VM height [px]");
  cli::add_integer(app, "--width", w, 1, 4096, "VM width [px]");
  cli::add_number(app, "--wait", wait, 0, 600, "how long to wait for a learner [s]");
  return cli::run_cli("foresight-inject", app, argc, argv, [&] {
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
  });
}
