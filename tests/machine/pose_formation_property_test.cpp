// Poses do not depend on the adapter's timing (docs/interface.md, "Phase lock"): captures of
// every kind are made here — bursty and evenly spread buses, fixed and shuffled drive order,
// mid-burst starts, a drive that skips cycles, a drive at a multiple of the others' rate — and
// replayed once as sent and once with every frame's receive time delayed (order kept) up to
// half the silence, or handed over in groups with one receive time. From the third burst on the
// poses, their number, sequence numbers and values, must be those of the capture as sent.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "toolpose/machine/pose_assembler.hpp"

namespace toolpose::machine {
namespace {

struct Frame {
  std::int64_t t_ns;
  int axis;
  int burst;  // the value it carries: which burst it belongs to
};

struct Capture {
  std::vector<Frame> frames;  // as sent, in order
  std::int64_t period_ns;
  std::int64_t spread_ns;  // the largest spread of one burst
  bool bursty;             // spread ≤ P/4: phase lock applies
  bool skips;              // some axis misses some bursts
  std::string what;
};

enum class Delay { none, uniform, grouped_250us, grouped_1ms };

Capture make_capture(std::mt19937_64& rng) {
  auto uniform = [&](std::int64_t lo, std::int64_t hi) {
    return std::uniform_int_distribution<std::int64_t>(lo, hi)(rng);
  };
  Capture c;
  const int axes = static_cast<int>(uniform(2, 5));
  const std::int64_t periods[] = {500'000, 1'000'000, 2'000'000, 4'000'000};
  c.period_ns = periods[uniform(0, 3)];
  const std::int64_t p = c.period_ns;
  c.bursty = uniform(0, 3) != 0;
  const bool shuffled = c.bursty && uniform(0, 1) == 1;
  const bool multiple = uniform(0, 4) == 0;  // axis 0 every burst, the others every second
  c.skips = multiple || uniform(0, 3) == 0;
  const std::int64_t spread = c.bursty ? uniform(0, p / 4) : 0;
  std::vector<std::int64_t> fixed(static_cast<std::size_t>(axes));
  for (int a = 0; a < axes; ++a) {
    fixed[static_cast<std::size_t>(a)] =
        c.bursty ? (axes == 1 ? 0 : spread * a / (axes - 1)) : p * a / axes;
  }
  c.spread_ns = c.bursty ? spread : fixed.back();
  const int bursts = 200;
  const int start_at = static_cast<int>(uniform(0, axes - 1));  // frames of burst 0 missed
  const std::int64_t t0 = 1'765'000'000'000'000'000 + uniform(0, p);
  for (int k = 0; k < bursts; ++k) {
    std::vector<int> order(static_cast<std::size_t>(axes));
    std::iota(order.begin(), order.end(), 0);
    std::vector<std::int64_t> offset = fixed;
    if (shuffled) {
      std::shuffle(order.begin(), order.end(), rng);
      // Each burst its own offsets within the spread: the first at 0, the last at the spread.
      for (std::size_t i = 0; i < offset.size(); ++i)
        offset[i] = i == 0 ? 0 : i + 1 == offset.size() ? spread : uniform(0, spread);
      std::sort(offset.begin(), offset.end());
    }
    for (int i = 0; i < axes; ++i) {
      const int axis = order[static_cast<std::size_t>(i)];
      if (k == 0 && i < start_at) continue;               // a capture started mid-burst
      if (multiple && axis != 0 && k % 2 == 1) continue;  // a slower drive
      if (c.skips && !multiple && k > 3 && uniform(0, 40) == 0) continue;  // a skipped cycle
      c.frames.push_back({t0 + k * p + offset[static_cast<std::size_t>(i)], axis, k});
    }
  }
  c.what = std::to_string(axes) + " axes, P " + std::to_string(p) + " ns, spread " +
           std::to_string(c.spread_ns) + (c.bursty ? " bursty" : " even") +
           (shuffled ? " shuffled" : "") + (multiple ? " multiple-rate" : "") +
           (c.skips && !multiple ? " skips" : "") + ", starts at frame " + std::to_string(start_at);
  return c;
}

// Receive times: the send times delayed by up to `bound`, the order kept.
std::vector<std::int64_t> receive_times(const Capture& c, Delay d, std::int64_t bound,
                                        std::mt19937_64& rng) {
  std::vector<std::int64_t> r(c.frames.size());
  std::int64_t previous = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    const std::int64_t t = c.frames[i].t_ns;
    std::int64_t v = t;
    if (d == Delay::uniform) {
      v = t + std::uniform_int_distribution<std::int64_t>(0, bound)(rng);
    } else if (d != Delay::none) {
      // One receive time for each group (a USB adapter's transfer): the end of its interval.
      const std::int64_t g = d == Delay::grouped_250us ? 250'000 : 1'000'000;
      v = (t / g + 1) * g;
    }
    v = std::max(v, previous);  // order kept: never before the frame sent before it
    r[i] = previous = v;
  }
  return r;
}

struct Formed {
  std::uint64_t sequence;
  std::vector<double> values;
  bool operator==(const Formed&) const = default;
};

std::vector<Formed> form(const Capture& c, const std::vector<std::int64_t>& times, int axes,
                         bool hold) {
  AssemblerOptions options;
  options.hold_first_frames = hold;
  PoseAssembler a(static_cast<std::size_t>(axes), options);
  std::vector<Formed> out;
  auto on_pose = [&](const FormedPose& p) {
    Formed f{p.sequence, {}};
    for (const AxisState& s : p.axes) f.values.push_back(s.value);
    out.push_back(std::move(f));
  };
  for (std::size_t i = 0; i < c.frames.size(); ++i) {
    const AxisSample s{c.frames[i].axis, static_cast<double>(c.frames[i].burst), false};
    a.add_frame(times[i], std::span<const AxisSample>(&s, 1), on_pose);
  }
  a.finish(on_pose);
  return out;
}

// The poses from the first whose every value comes from the third burst (index 2) or later.
std::vector<Formed> from_third_burst(const std::vector<Formed>& poses) {
  auto it = std::find_if(poses.begin(), poses.end(), [](const Formed& f) {
    return *std::min_element(f.values.begin(), f.values.end()) >= 2;
  });
  return {it, poses.end()};
}

struct Outcome {
  int compared = 0;  // delayed captures
  int differ = 0;    // of those, with other poses than the capture as sent
  int bursty = 0;    // bursty captures without skips
  int mixed = 0;     // of those, with a pose that mixes two bursts from the third burst on
};

// Every seed's capture, delayed in each way up to `fraction` of half the silence.
Outcome run_seeds(double fraction, bool hold = false) {
  Outcome o;
  for (std::uint64_t seed = 1; seed <= 1200; ++seed) {
    std::mt19937_64 rng(seed);
    const Capture c = make_capture(rng);
    int axes = 0;
    for (const Frame& f : c.frames) axes = std::max(axes, f.axis + 1);
    const std::vector<Formed> sent = form(c, receive_times(c, Delay::none, 0, rng), axes, hold);
    EXPECT_GT(sent.size(), 90u) << c.what;
    const std::vector<Formed> reference = from_third_burst(sent);
    const auto bound =
        static_cast<std::int64_t>(fraction * static_cast<double>(c.period_ns - c.spread_ns) / 2);
    for (Delay d : {Delay::uniform, Delay::grouped_250us, Delay::grouped_1ms}) {
      if (d == Delay::grouped_250us && bound < 250'000) continue;  // beyond the bound
      if (d == Delay::grouped_1ms && bound < 1'000'000) continue;
      const std::vector<Formed> delayed =
          from_third_burst(form(c, receive_times(c, d, bound, rng), axes, hold));
      ++o.compared;
      if (delayed != reference && ++o.differ <= 3) {
        std::printf("differs: seed %llu: %s, delay mode %d: %zu poses, not %zu\n",
                    static_cast<unsigned long long>(seed), c.what.c_str(), static_cast<int>(d),
                    delayed.size(), reference.size());
      }
    }
    // Round 2's promise: a bursty capture is in phase from its third burst on, every pose of
    // one burst.
    if (c.bursty && !c.skips) {
      ++o.bursty;
      const bool mixes = std::any_of(reference.begin(), reference.end(), [](const Formed& f) {
        return *std::min_element(f.values.begin(), f.values.end()) !=
               *std::max_element(f.values.begin(), f.values.end());
      });
      if (mixes) ADD_FAILURE() << "seed " << seed << ": " << c.what << " mixes bursts";
      o.mixed += mixes ? 1 : 0;
      EXPECT_GE(reference.size(), 197u) << c.what;  // one pose per burst
    }
  }
  std::printf(
      "delays up to %.2f of half the silence%s: %d of %d delayed captures differ; %d of %d "
      "bursty captures mix bursts\n",
      fraction, hold ? ", first frames held" : "", o.differ, o.compared, o.mixed, o.bursty);
  return o;
}

// Measured (docs/performance.md, "Pose formation"): up to half the bound no delayed capture of
// the 1200 forms other poses from its third burst on. Closer to the bound a capture's first
// bursts, where the period is known only from two or three intervals that the delays shift by
// up to half the silence each, still differ in about one capture in fifty (45 of 2297; 9 of
// 2235 at three quarters). The thresholds hold those figures, so that a change that makes them
// worse fails; docs/interface.md states the gap to the rule.
TEST(PoseFormationProperty, DelaysUpToAQuarterOfTheBoundChangeNoPose) {
  const Outcome o = run_seeds(0.25);
  EXPECT_GT(o.compared, 1400);
  EXPECT_GT(o.bursty, 300);
  EXPECT_EQ(o.mixed, 0);
  EXPECT_EQ(o.differ, 0) << "of " << o.compared;
}

TEST(PoseFormationProperty, DelaysUpToHalfTheBoundChangeNoPose) {
  const Outcome o = run_seeds(0.5);
  EXPECT_GT(o.compared, 1700);
  EXPECT_EQ(o.mixed, 0);
  EXPECT_EQ(o.differ, 0) << "of " << o.compared;
}

TEST(PoseFormationProperty, DelaysUpToTheBound) {
  const Outcome o = run_seeds(1.0);
  EXPECT_GT(o.compared, 2000);
  EXPECT_EQ(o.mixed, 0);
  EXPECT_LE(o.differ, o.compared / 40) << "of " << o.compared;
}

// With the first frames held (docs/interface.md, "The first frames are held"), as `toolpose
// replay` and `toolposed` form poses, the period and the phase come from many bursts before any
// pose is formed: no delayed capture forms other poses from its third burst on, up to the full
// bound (docs/performance.md, "Pose formation").
TEST(PoseFormationProperty, WithTheFirstFramesHeldDelaysUpToTheBoundChangeNoPose) {
  for (double fraction : {0.25, 0.5, 0.75, 1.0}) {
    const Outcome o = run_seeds(fraction, true);
    EXPECT_GT(o.compared, 1400);
    EXPECT_EQ(o.mixed, 0);
    EXPECT_EQ(o.differ, 0) << "of " << o.compared << " at " << fraction << " of the bound";
  }
}

}  // namespace
}  // namespace toolpose::machine
