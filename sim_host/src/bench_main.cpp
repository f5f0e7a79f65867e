// contour_bench: host timing of the library's hot paths in double and float.
//   contour_bench [--out DIR] [--quick] [--target-counts FILE] [--target-counts-m7 FILE]
// Prints median and worst-case nanoseconds per call and writes DIR/bench.json.
// Build it from the host-release preset (-O3, NDEBUG) for meaningful figures.
#include <contour/contour_error.hpp>
#include <contour/ik_spherical.hpp>
#include <contour/paper_cases.hpp>
#include <contour/q_filter.hpp>
#include <contour/racer3.hpp>
#include <contour/sim/bench.hpp>
#include <contour/dynamics.hpp>
#include <contour/joint_reference.hpp>
#include <contour/kinematics.hpp>
#include <contour/learning.hpp>
#include <contour/racer3_dynamics.hpp>
#include <contour/servo.hpp>
#include <contour/sim/drive_adapter.hpp>
#include <contour/sim/plant.hpp>
#include <contour/sim/racer3_plant.hpp>
#include <contour/sim/racer3_setup.hpp>

#include <cstdio>
#include <filesystem>
#include <system_error>
#include <cstring>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace contour;

template <typename S>
std::vector<JointVector<S, 6>> random_configurations(const SerialChain<S, 6>& model, int count,
                                                     std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<JointVector<S, 6>> qs;
  for (int k = 0; k < count; ++k) {
    JointVector<S, 6> q;
    for (int i = 0; i < 6; ++i) {
      // Joint 6 spans +-2700 deg; sample it over one turn like the others.
      const double lo = std::max(double(model.joints[i].q_min), -3.0);
      const double hi = std::min(double(model.joints[i].q_max), 3.0);
      q[i] = S(std::uniform_real_distribution<double>(lo, hi)(rng));
    }
    qs.push_back(q);
  }
  return qs;
}

template <typename S>
void bench_kinematics(const char* suffix, int batches, std::vector<sim::BenchFigure>& out) {
  const SerialChain<S, 6> model = racer3::model<S>();
  ChainData<S, 6> data;
  const auto qs = random_configurations(model, 1024, 7u);
  volatile S sink = S(0);
  const auto pick = [&](long i) -> const JointVector<S, 6>& { return qs[std::size_t(i) & 1023u]; };

  out.push_back(sim::time_per_call(std::string("fk_") + suffix, batches, 200, [&](long i) {
    if (forward_kinematics(model, data, pick(i)).ok()) sink = sink + data.tcp.position.x();
  }));
  out.push_back(sim::time_per_call(std::string("fk_jacobian_") + suffix, batches, 200, [&](long i) {
    if (forward_kinematics_jacobian(model, data, pick(i)).ok()) sink = sink + data.jacobian(0, 0);
  }));

  // Warm-started IK as the learning update uses it: the seed is the previous sample's
  // solution, here the true configuration moved by up to 2 mrad per joint.
  std::mt19937 rng(11u);
  std::uniform_real_distribution<double> nudge(-2e-3, 2e-3);
  std::vector<Pose<S>> targets;
  std::vector<JointVector<S, 6>> seeds;
  for (const auto& q : qs) {
    if (!forward_kinematics(model, data, q).ok()) continue;
    targets.push_back(data.tcp);
    JointVector<S, 6> seed = q;
    for (int j = 0; j < 6; ++j) seed[j] += S(nudge(rng));
    seeds.push_back(seed);
  }
  const IkOptions<S> options;
  JointVector<S, 6> solution;
  const std::size_t n = targets.size();
  out.push_back(sim::time_per_call(std::string("ik_") + suffix, batches, 20, [&](long i) {
    const std::size_t k = std::size_t(i) % n;
    if (inverse_kinematics(model, data, targets[k], seeds[k], options, solution).ok()) sink = sink + solution[0];
  }));
}

// Contouring error estimation per sample over a whole Case 1 pass at 5 kHz (the
// ellipse: its ends are the hard part of the search), with an actual path offset from
// the reference by a smooth 0.3 mm error and the time lag of a real servo (2 ms). Each
// batch is one whole pass; the figure is the batch time over its sample count.
// cee_newton runs the pass as the learning update does, each Newton search started
// from the previous sample's t* (next_guess) and the window's search skipped where the
// pass's WindowCertificate holds; cee_newton_uncertified is the same pass without the
// certificate, and cee_newton_cold starts each search from the sample's own time. The
// reference is sampled from the curve in double for both
// precisions, as the simulation and the firmware tables sample theirs: a curve
// evaluated in float puts its own rounding (~4e-9 m) into the samples, a wiggle whose
// acceleration is far above the ellipse's and defeats the search's convexity bounds.
// The *_compact_float figures search the same reference stored in codes
// (CompactReference), as the pil_load image keeps a contour read at run time: what
// decoding the samples costs the search.
template <typename S, typename Reference = SampledReference<S, 40000>>
void bench_contour_error(const char* suffix, int passes, std::vector<sim::BenchFigure>& out) {
  static Reference ref;
  const paper::Case1Ellipse<double> ellipse;
  if (!paper::sample_reference(ellipse, S(5000), ref).ok()) {
    std::fprintf(stderr, "contour_bench: cannot sample Case 1\n");
    return;
  }
  const std::int32_t begin = ref.metric_begin(), end = ref.metric_end();
  std::vector<Vec3<S>> actual(static_cast<std::size_t>(ref.size()));
  for (std::int32_t k = 0; k < ref.size(); ++k) {
    const std::int32_t lagged = std::max(0, k - 10);
    const double phase = 2.0 * 3.14159265358979 * k / 700.0;
    const Vec3<S> offset(S(3e-4 * std::sin(phase)), S(3e-4 * std::cos(1.3 * phase)), S(1e-4 * std::sin(0.7 * phase)));
    actual[static_cast<std::size_t>(k)] = ref.sample_position(lagged) + offset;
  }
  const Mat3<S> rotation = ellipse.rotation(0.0).template cast<S>();
  const NewtonCeeOptions<S> options;
  volatile S sink = S(0);
  const int samples = end - begin;
  ContourError<S> e;
  // One pass as the learning update runs it, with the pass's certificate or none.
  const auto pass = [&](WindowCertificate<S>* certificate) {
    GridPoint<S> guess = ref.at_sample(begin);
    if (certificate != nullptr) certificate->reset();
    for (std::int32_t k = begin; k < end; ++k) {
      if (newton_contour_error(ref, k, actual[std::size_t(k)], rotation, options, e, &guess, certificate).ok()) {
        sink = sink + e.position.x();
        guess = next_guess<S>(ref, e.t_star);
      }
    }
  };
  WindowCertificate<S> certificate;
  sim::BenchFigure newton =
      sim::time_per_call(std::string("cee_newton_") + suffix, passes, 1, [&](long) { pass(&certificate); });
  sim::BenchFigure uncertified =
      sim::time_per_call(std::string("cee_newton_uncertified_") + suffix, passes, 1, [&](long) { pass(nullptr); });
  sim::BenchFigure cold = sim::time_per_call(std::string("cee_newton_cold_") + suffix, passes, 1, [&](long) {
    for (std::int32_t k = begin; k < end; ++k) {
      if (newton_contour_error(ref, k, actual[std::size_t(k)], rotation, options, e).ok()) sink = sink + e.position.x();
    }
  });
  sim::BenchFigure line = sim::time_per_call(std::string("cee_line_") + suffix, passes, 1, [&](long) {
    for (std::int32_t k = begin; k < end; ++k) {
      if (line_contour_error(ref, k, actual[std::size_t(k)], rotation, e).ok()) sink = sink + e.position.x();
    }
  });
  for (sim::BenchFigure* f : {&newton, &uncertified, &cold, &line}) {
    f->median_ns /= samples;
    f->max_ns /= samples;
    f->unit = "sample (Case 1 at 5 kHz)";
    out.push_back(*f);
  }
}

// One servo tick (latch, PID + G(q) by RNEA, command) and one plant tick (4 RK4
// substeps of the lumped model, double) through the HAL, as contour_sim runs them,
// along the Case 2 joint reference at a 1 kHz grid. Each batch is 100 ticks; the
// time of each part is taken with a clock read around it, less the clock's own cost.
template <typename S>
void bench_servo_plant(const char* suffix, int batches, std::vector<sim::BenchFigure>& out) {
  constexpr int dof = 6;
  constexpr std::int32_t n = 2001;
  static SampledReference<S, n> ref;
  if (!paper::sample_reference(paper::Case2Astroid<double>{}, S(1000), ref).ok()) return;
  const SerialChain<S, dof> model = racer3::model<S>();
  ChainData<S, dof> data;
  static JointReference<S, dof, n> joints;
  if (!joints.reset(5, S(1) / S(5000)).ok()) return;
  std::vector<Vec6<S>> q_d(static_cast<std::size_t>(ref.size()));
  if (!joint_reference_by_ik(model, data, ref, racer3::contour_seed<S>(), IkOptions<S>{},
                             Span<Vec6<S>>(q_d.data(), ref.size()))
           .ok()) {
    return;
  }
  for (const Vec6<S>& q : q_d) {
    if (!joints.push_back(q).ok()) return;
  }
  const sim::PlantParameters<double, dof> parameters = sim::racer3::plant_parameters<double>(sim::racer3::payload_kg<double>());
  sim::LumpedPlant<double, dof> plant(parameters, 1);
  sim::DriveAdapter<S> drives(plant.drives());
  RigidBodyGravity<S, dof> gravity(racer3::rigid_body_model<S>(sim::racer3::payload_kg<S>()));
  static Servo<S, dof, n, RigidBodyGravity<S, dof>> servo(gravity);
  if (!servo.configure(sim::racer3::servo_config<S>()).ok()) return;
  const auto start_pass = [&]() {
    servo.stop(drives);
    return plant.reset_at_rest(joints.sample(0).template cast<double>()).ok() && servo.start_pass(joints, drives).ok();
  };
  if (!start_pass()) return;
  using clock = std::chrono::steady_clock;
  double clock_cost = 0;
  {
    const auto a = clock::now();
    for (int i = 0; i < 10000; ++i) (void)clock::now();
    clock_cost = std::chrono::duration<double, std::nano>(clock::now() - a).count() / 10000.0;
  }
  std::vector<double> tick_ns, plant_ns;
  std::int32_t ticks_in_pass = 0;
  for (int b = 0; b < batches; ++b) {
    double tick_sum = 0, plant_sum = 0;
    for (int i = 0; i < 100; ++i) {
      if (ticks_in_pass == joints.pass_ticks()) {
        if (!start_pass()) return;
        ticks_in_pass = 0;
      }
      const auto t0 = clock::now();
      const Status s = servo.tick(plant.encoders(), drives);
      const auto t1 = clock::now();
      const Status a = plant.advance();
      const auto t2 = clock::now();
      if (!s.ok() || !a.ok()) return;
      ++ticks_in_pass;
      tick_sum += std::chrono::duration<double, std::nano>(t1 - t0).count() - clock_cost;
      plant_sum += std::chrono::duration<double, std::nano>(t2 - t1).count() - clock_cost;
    }
    tick_ns.push_back(tick_sum / 100);
    plant_ns.push_back(plant_sum / 100);
  }
  const auto figure = [](const std::string& name, std::vector<double>& v, const char* unit) {
    std::sort(v.begin(), v.end());
    sim::BenchFigure f;
    f.name = name;
    f.median_ns = v[v.size() / 2];
    f.max_ns = v.back();
    f.unit = unit;
    return f;
  };
  out.push_back(figure(std::string("servo_tick_") + suffix, tick_ns, "tick (6 axes, PID + G(q) by RNEA)"));
  if (std::string(suffix) == "double") {
    out.push_back(figure("plant_tick_double", plant_ns, "tick (4 RK4 substeps of the lumped model)"));
  }
}

// One whole learning update of the Newton-ILC (C4): forward kinematics, Newton CEE
// against the original reference, the zero-phase Q on 6 channels, the compensation and
// the inverse kinematics of every sample, for a 10,001-sample pass (Case 2 at 5 kHz).
// The measured joints are the joint reference displaced by smooth offsets of 0.1 mrad.
template <typename S>
void bench_learning(const char* suffix, int passes, std::vector<sim::BenchFigure>& out) {
  constexpr std::int32_t n = 10001;
  static SampledReference<S, n> ref;
  if (!paper::sample_reference(paper::Case2Astroid<double>{}, S(5000), ref).ok()) return;
  const SerialChain<S, 6> model = racer3::model<S>();
  ChainData<S, 6> data;
  std::vector<Vec6<S>> q_d(static_cast<std::size_t>(n)), log(static_cast<std::size_t>(n));
  if (!joint_reference_by_ik(model, data, ref, racer3::contour_seed<S>(), IkOptions<S>{}, Span<Vec6<S>>(q_d.data(), n))
           .ok()) {
    return;
  }
  static TaskIlc<S, n> ilc(TaskErrorEstimate::newton);
  volatile S sink = S(0);
  // The measured pass, made once: the update consumes its log as the work buffer, so
  // each timed call starts from a copy (making the pass there would add its 60,006
  // sines, 7-8 % of the figure, to the update's time).
  std::vector<Vec6<S>> measured(static_cast<std::size_t>(n));
  for (std::int32_t k = 0; k < n; ++k) {
    Vec6<S> offset;
    for (int i = 0; i < 6; ++i) offset[i] = S(1e-4) * S(std::sin(0.003 * k + i));
    measured[std::size_t(k)] = q_d[std::size_t(k)] + offset;
  }
  sim::BenchFigure f = sim::time_per_call(std::string("learning_update_10k_") + suffix, passes, 1, [&](long) {
    if (!ilc.reset(Span<const Vec6<S>>(q_d.data(), n)).ok()) return;
    log = measured;
    const LearningReport<S> r = ilc.update(model, ref, Span<Vec6<S>>(log.data(), n));
    if (r.committed) sink = sink + r.indexes.eps_p_rms;
  });
  f.unit = "update (10,001 samples, C4)";
  out.push_back(f);

  // Where the update's time goes: each stage over the same pass in a loop of its own,
  // per sample (the update runs forward kinematics twice: the measured joints and the
  // joint reference the correction is added to).
  std::vector<Pose<S>> tcp(static_cast<std::size_t>(n)), target(static_cast<std::size_t>(n));
  std::vector<ContourError<S>> error(static_cast<std::size_t>(n));
  log = measured;
  const NewtonCeeOptions<S> cee;
  const auto stage = [&](const char* name, auto&& body) {
    sim::BenchFigure g = sim::time_per_call(std::string("learning_stage_") + name + "_" + suffix, passes, 1, [&](long) {
      for (std::int32_t k = 0; k < n; ++k) body(std::size_t(k));
    });
    g.median_ns /= n;
    g.max_ns /= n;
    g.unit = "sample (the update's pass)";
    out.push_back(g);
  };
  stage("fk", [&](std::size_t k) {
    if (forward_kinematics(model, data, log[k]).ok()) tcp[k] = data.tcp;
  });
  GridPoint<S> guess = ref.at_sample(0);
  WindowCertificate<S> certificate;
  stage("cee", [&](std::size_t k) {
    if (k == 0) {
      guess = ref.at_sample(0);
      certificate.reset();
    }
    const std::int32_t i = static_cast<std::int32_t>(k);
    if (newton_contour_error(ref, i, tcp[k].position, tcp[k].rotation, cee, error[k], &guess, &certificate).ok()) {
      guess = next_guess<S>(ref, error[k].t_star);
    }
  });
  stage("so3", [&](std::size_t k) {
    const Vec3<S> w = so3_log(error[k].rotation);
    target[k].position = tcp[k].position + error[k].position;
    target[k].rotation.noalias() = so3_exp<S>(w) * tcp[k].rotation;
  });
  JointVector<S, 6> solution;
  stage("ik", [&](std::size_t k) {
    if (solve_inverse_kinematics(model, data, target[k], log[k], IkOptions<S>{}, solution).ok()) {
      sink = sink + solution[0];
    }
  });
  const Result<Biquad<S>> q = make_paper_q_filter<S>(S(5000));
  static ZeroPhaseScratch<S, 6, 256> scratch;
  const std::int32_t pad = q.ok() ? suggested_pad(q.value(), S(3), 256) : 1;
  std::vector<Vec6<S>> channels(static_cast<std::size_t>(n));
  sim::BenchFigure filter = sim::time_per_call(std::string("learning_stage_q_") + suffix, passes, 1, [&](long) {
    channels = log;
    if (q.ok() && zero_phase_filter<S, 6>(q.value(), Span<Vec6<S>>(channels.data(), n), scratch.span(pad)).ok()) {
      sink = sink + channels[0][0];
    }
  });
  filter.median_ns /= n;
  filter.max_ns /= n;
  filter.unit = "sample (6 channels, zero phase, with a copy of the pass)";
  out.push_back(filter);
}

// The lines "target_<name>_counts N" of run_pil.sh --bench (`file`; none when empty),
// as "<prefix>target_<name>" with the instructions the counts stand for (the file's
// loop of 200000 instructions calibrates), printed under `title`.
void read_target_counts(const std::string& file, const std::string& prefix, const char* title,
                        std::vector<sim::TargetCount>& targets) {
  if (file.empty()) return;
  std::vector<sim::TargetCount> read;
  if (std::FILE* f = std::fopen(file.c_str(), "r")) {
    char name[128];
    long long n = 0;
    while (std::fscanf(f, "%127s %lld", name, &n) == 2) {
      std::string key = name;
      const std::string suffix = "_counts";
      if (key.size() > suffix.size() && key.compare(key.size() - suffix.size(), suffix.size(), suffix) == 0) {
        key.erase(key.size() - suffix.size());
      }
      read.push_back(sim::TargetCount{prefix + key, n, 0});
    }
    std::fclose(f);
  }
  double per_count = 0;
  for (const sim::TargetCount& t : read) {
    if (t.name == prefix + "target_loop_200000_instructions" && t.counts > 0) per_count = 200000.0 / double(t.counts);
  }
  std::printf("\n%-48s %14s %14s\n", title, "SysTick counts", "instructions");
  for (sim::TargetCount& t : read) {
    t.instructions = per_count * double(t.counts);
    std::printf("%-48s %14lld %14.0f\n", t.name.c_str(), t.counts, t.instructions);
    targets.push_back(t);
  }
  if (read.empty()) std::printf("(no target counts in %s)\n", file.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_dir = "out";
  int batches = 2000;
  std::string target_file;     // lines "target_<name>_counts N" from port/pil/run_pil.sh --bench
  std::string target_file_m7;  // the same from run_pil.sh --target cortex-m7 --bench
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
      out_dir = argv[++i];
    } else if (std::strcmp(argv[i], "--target-counts") == 0 && i + 1 < argc) {
      target_file = argv[++i];
    } else if (std::strcmp(argv[i], "--target-counts-m7") == 0 && i + 1 < argc) {
      target_file_m7 = argv[++i];
    } else if (std::strcmp(argv[i], "--quick") == 0) {
      batches = 100;
    } else {
      std::fprintf(stderr, "usage: contour_bench [--out DIR] [--quick] [--target-counts FILE] [--target-counts-m7 FILE]\n");
      return 2;
    }
  }
  std::vector<sim::BenchFigure> figures;
  bench_kinematics<double>("double", batches, figures);
  bench_kinematics<float>("float", batches, figures);
  const int passes = batches >= 1000 ? 21 : 5;
  bench_contour_error<double>("double", passes, figures);
  bench_contour_error<float>("float", passes, figures);
  bench_contour_error<float, CompactReference<float, 40000>>("compact_float", passes, figures);
  bench_servo_plant<double>("double", batches >= 1000 ? 500 : 50, figures);
  bench_servo_plant<float>("float", batches >= 1000 ? 500 : 50, figures);
  bench_learning<double>("double", passes, figures);
  bench_learning<float>("float", passes, figures);
  sim::print_figures(figures);
  std::vector<sim::TargetCount> targets;
  // Cortex-M4F (netduinoplus2) under the names of its first figures; Cortex-M7
  // (mps2-an500) prefixed cortex_m7_.
  read_target_counts(target_file, "", "target (Cortex-M4F, STM32F405 in QEMU, icount)", targets);
  read_target_counts(target_file_m7, "cortex_m7_", "target (Cortex-M7, mps2-an500 in QEMU, icount)", targets);
  std::error_code made;
  std::filesystem::create_directories(out_dir, made);
  const std::string path = out_dir + "/bench.json";
  if (!sim::write_json(path, figures, targets)) {
    std::fprintf(stderr, "contour_bench: cannot write %s\n", path.c_str());
    return 1;
  }
  std::printf("wrote %s\n", path.c_str());
  return 0;
}
