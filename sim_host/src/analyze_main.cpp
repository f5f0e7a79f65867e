// contour_analyze: Theorem 1 as a tool (sim_host/include/contour/sim/analysis.hpp).
//   contour_analyze --case ellipse|astroid|FILE.csv --controller joint-ilc|ccilc|newton-ilc
//                   --out DIR [learning flags of contour_sim] [--markov-length SECONDS]
//                   [--pulse-spacing SECONDS] [--pulse-amplitude RAD] [--steps N] [--seed S]
//                   [--orientation-weight M] [--no-plots]
// 1. Identifies the closed loop (servo + plant, noise and disturbance off) around the
//    contour: the Markov parameters of dS -> dq from +-pulses of the joint reference
//    (central differences about q_d), and how well they predict a seeded smooth
//    excitation they were not fitted on (model_fit_error_pct).
// 2. Lifts the controller's learning law on that model (eq. 24: joint space for C2, the
//    task-space maps of C3/C4 along the contour) and reports the spectral radius
//    (Arnoldi) and the largest singular value (Lanczos on A^T A), matrix-free, with
//    where its singular vector and that vector's image peak (task space: in the norm
//    that weighs a rotation as --orientation-weight metres per radian, default 1).
// 3. The frequency view per joint and, for C3/C4, per task direction (normal, binormal,
//    along-path, orientation): |Q (1 - L e^{jwp} T)| (accumulated form) or
//    |1 - L Q e^{jwp} T| (increment form), the worst value and its frequency, and the
//    bands above 1. Writes DIR/analysis.json, DIR/frequency.csv, DIR/markov.csv and
//    DIR/frequency.png (gnuplot).
// Exit status: 0 done, 1 the analysis could not run, 2 usage.
#include <contour/sim/analysis.hpp>
#include <contour/sim/closed_loop.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace {

using namespace contour;
using namespace contour::sim;
using analysis::Signal;
constexpr int dof = contour::sim::racer3::dof;

int usage(const std::string& why) {
  std::fprintf(stderr,
               "contour_analyze: %s\nusage: contour_analyze --case ellipse|astroid|FILE.csv --controller "
               "joint-ilc|ccilc|newton-ilc --out DIR [--learning paper|default] [--gain L] [--q-cutoff HZ] "
               "[--q-zeta Z] [--form increment|accumulated] [--q-edge reflect|zero|mirror] [--lead SECONDS] [--markov-length SECONDS] "
               "[--pulse-spacing SECONDS] [--pulse-amplitude RAD] [--steps N] [--seed S] [--orientation-weight M] "
               "[--no-plots]\n",
               why.c_str());
  return 2;
}

struct Curve {
  std::string name;
  std::vector<double> value;
};

struct Worst {
  double value = 0, hz = 0;
  std::vector<std::pair<double, double>> bands;  // where the curve exceeds 1, Hz
};

Worst worst_of(const Curve& c, const std::vector<double>& hz) {
  Worst w;
  bool in = false;
  for (std::size_t i = 0; i < hz.size(); ++i) {
    if (c.value[i] > w.value) {
      w.value = c.value[i];
      w.hz = hz[i];
    }
    // Above 1 by more than rounding: where Q is ~0 the curves are 1 to ~1e-12.
    const bool above = c.value[i] > 1 + 1e-6;
    if (above && !in) w.bands.emplace_back(hz[i], hz[i]);
    if (above) w.bands.back().second = hz[i];
    in = above;
  }
  return w;
}

std::string json_bands(const Worst& w) {
  std::string s = "[";
  for (std::size_t i = 0; i < w.bands.size(); ++i) {
    char b[64];
    std::snprintf(b, sizeof b, "%s[%.4g, %.4g]", i ? ", " : "", w.bands[i].first, w.bands[i].second);
    s += b;
  }
  return s + "]";
}

// The command line.
struct Args {
  ExperimentOptions opt;
  std::string out_dir;
  double markov_s = 0.4;
  double spacing_s = 0;  // > 0: the time-varying model, a pulse position every spacing_s
  // rad, ~10 um at the TCP, the size of one pass's learning increment near convergence:
  // the closed loop is linear only in the small. The model's fit on the pass it was not
  // fitted on is best from 1e-5 to 3e-5 rad on both cases (README, "Analysis": larger
  // pulses move the drives' Coulomb friction through its saturation differently at each
  // speed reversal, smaller ones are a few encoder counts).
  double amplitude = 2e-5;
  int steps = 60;
  std::uint64_t seed = 1;
  double orientation_weight = 1;  // m per rad: the task-space norm of the singular values
  bool plots = true;
};

// One option at argv[i] (its value consumed by advancing i): 0, or usage()'s exit code.
int parse_option(int argc, char** argv, int& i, Args& a, bool& have_controller) {
  const std::string s = argv[i];
  const bool has_value = i + 1 < argc;
  std::string why;
  if (s == "--case" && has_value) {
    a.opt.case_name = argv[++i];
  } else if (s == "--controller" && has_value) {
    if (!parse_controller(argv[++i], a.opt.controller) || a.opt.controller == Controller::pid) {
      return usage("--controller is joint-ilc, ccilc or newton-ilc");
    }
    have_controller = true;
  } else if (s == "--out" && has_value) {
    a.out_dir = argv[++i];
  } else if (s == "--markov-length" && has_value) {
    a.markov_s = std::strtod(argv[++i], nullptr);
    if (!(a.markov_s > 0 && a.markov_s <= 5)) return usage("--markov-length is (0, 5] s");
  } else if (s == "--pulse-amplitude" && has_value) {
    a.amplitude = std::strtod(argv[++i], nullptr);
    if (!(a.amplitude > 0 && a.amplitude <= 0.1)) return usage("--pulse-amplitude is (0, 0.1] rad");
  } else if (s == "--pulse-spacing" && has_value) {
    a.spacing_s = std::strtod(argv[++i], nullptr);
    if (!(a.spacing_s > 0 && a.spacing_s <= 5)) return usage("--pulse-spacing is (0, 5] s");
  } else if (s == "--steps" && has_value) {
    a.steps = std::atoi(argv[++i]);
    if (a.steps < 2 || a.steps > 1000) return usage("--steps is 2..1000");
  } else if (s == "--orientation-weight" && has_value) {
    a.orientation_weight = std::strtod(argv[++i], nullptr);
    if (!(a.orientation_weight > 0 && a.orientation_weight <= 1e3)) {
      return usage("--orientation-weight is (0, 1000] m/rad");
    }
  } else if (s == "--seed" && has_value) {
    a.seed = std::strtoull(argv[++i], nullptr, 10);
  } else if (s == "--no-plots") {
    a.plots = false;
  } else if (has_value && parse_learning_flag(s, argv[i + 1], a.opt.learning, why) != 0) {
    if (!why.empty()) return usage(why);
    ++i;
  } else {
    return usage("unknown or incomplete argument '" + s + "'");
  }
  return 0;
}

int parse_args(int argc, char** argv, Args& a) {
  a.opt.noise_scale = 0;
  a.opt.disturbance_scale = 0;
  bool have_controller = false;
  for (int i = 1; i < argc; ++i) {
    if (const int rc = parse_option(argc, argv, i, a, have_controller); rc != 0) return rc;
  }
  if (!have_controller || a.out_dir.empty()) return usage("--controller and --out are required");
  return 0;
}

// Step 1: the contour, q_d, the deterministic closed loop, and its identified model.
struct Identified {
  std::unique_ptr<SampledReference<double, host_grid_capacity>> ref =
      std::make_unique<SampledReference<double, host_grid_capacity>>();
  int n = 0;
  double rate = 0;
  SerialChain<double, dof> model = contour::racer3::model<double>();
  ChainData<double, dof> data;
  std::vector<LearningSample<double>> q_d;
  int passes = 0;      // identification passes run
  int spacing = 0;     // samples between pulse positions
  analysis::VaryingModel tv;
  analysis::MarkovModel t;  // tv's average, the time-invariant model
  Signal u_fit, y_fit, y_model;  // the excitation not fitted on, its response, the model's prediction
  double fit_pct = 0, lti_fit_pct = 0;
  std::vector<double> joint_fit_pct;
};

std::string identify(const Args& a, Identified& id) {
  const ExperimentOptions& opt = a.opt;
  if (std::string e = load_case(opt.case_name, opt.grid_rate_hz, *id.ref); !e.empty()) return e;
  const int n = id.n = id.ref->size();
  const double rate = id.rate = 1.0 / double(id.ref->dt());
  id.q_d.resize(static_cast<std::size_t>(n));
  if (const Status s = joint_reference_by_ik(id.model, id.data, *id.ref, contour::racer3::contour_seed<double>(),
                                             IkOptions<double>{}, Span<LearningSample<double>>(id.q_d.data(), n));
      !s.ok()) {
    return "unreachable contour: " + status_text(s);
  }
  ClosedLoop<double, double, LogFormat::dense> loop(opt);
  const auto ticks = static_cast<std::int32_t>(std::lround(double(id.ref->dt()) * tick_rate_hz));
  if (std::string e = loop.setup(opt, Span<const LearningSample<double>>(id.q_d.data(), n), ticks); !e.empty()) {
    return e;
  }
  std::vector<LearningSample<double>> s_ref(id.q_d.size());
  std::string pass_error;
  const auto measured = [&](const Signal& du, double sign) {
    Signal y(dof, n);
    for (int k = 0; k < n; ++k) {
      s_ref[static_cast<std::size_t>(k)] = id.q_d[static_cast<std::size_t>(k)] + sign * du.col(k);
    }
    std::string e = loop.set_reference(Span<const LearningSample<double>>(s_ref.data(), n));
    if (e.empty()) e = loop.run_pass(id.passes++, [](const auto&...) {});
    if (!e.empty()) {
      pass_error = e;
      return Signal();
    }
    const auto log = loop.servo().log();
    for (int k = 0; k < n; ++k) y.col(k) = log[k];
    return y;
  };
  // The linearization about q_d: central differences cancel the even-order terms.
  const auto response = [&](const Signal& du) -> Signal {
    const Signal plus = measured(du, 1), minus = measured(du, -1);
    if (plus.size() == 0 || minus.size() == 0) return Signal::Zero(dof, n);
    return (plus - minus) / 2;
  };

  const int length = std::max(2, static_cast<int>(std::lround(a.markov_s * rate)));
  const int first = std::max(1, static_cast<int>(std::lround(0.05 * rate)));
  // The time-invariant model: pulses every Markov length, their responses averaged. Or,
  // with --pulse-spacing, the time-varying one, whose columns are single pulses (a
  // pulse's response is not the sum of its parts where a joint crosses zero speed: the
  // friction's tanh saturates within an encoder count, so per-pulse columns fit worse
  // than their average; README, "Analysis").
  id.spacing = a.spacing_s > 0 ? std::max(1, static_cast<int>(std::lround(a.spacing_s * rate))) : length;
  if (a.spacing_s > 0) {
    id.tv = analysis::identify_varying(response, dof, n, length, id.spacing, a.amplitude, first);
  } else {
    id.tv.local.push_back(analysis::identify_markov(response, dof, n, length, a.amplitude, first));
    id.tv.nearest.assign(static_cast<std::size_t>(n), 0);
  }
  if (!pass_error.empty()) return pass_error;
  if (id.tv.length() == 0) return "the contour is shorter than one Markov window (--markov-length)";
  id.t = id.tv.average();
  const Result<Biquad<double>> excitation_filter = make_q_filter(10.0, 0.7, rate);
  id.u_fit = analysis::smooth_excitation(dof, n, a.amplitude, a.seed, excitation_filter.value());
  // Tapered in over the first 0.1 s: every pass starts at rest at q_d[0], so a
  // correction at sample 0 would be an initial-state step, not an input the model sees.
  const int taper = std::min(n, static_cast<int>(std::lround(0.1 * rate)));
  for (int k = 0; k < taper; ++k) id.u_fit.col(k) *= 0.5 * (1 - std::cos(contour::pi_v<double> * k / taper));
  id.y_fit = response(id.u_fit);
  if (!pass_error.empty()) return pass_error;
  // The model's prediction of the pass it was not fitted on, once: the fit errors
  // (overall, per joint) and fit.csv come from it.
  id.y_model = id.tv.apply(id.u_fit);
  id.fit_pct = id.y_fit.norm() > 0 ? 100.0 * (id.y_fit - id.y_model).norm() / id.y_fit.norm() : 0.0;
  id.lti_fit_pct = analysis::fit_error_pct(id.t, id.u_fit, id.y_fit);
  id.joint_fit_pct.assign(dof, 0.0);
  for (int j = 0; j < dof; ++j) {
    id.joint_fit_pct[static_cast<std::size_t>(j)] =
        100.0 * (id.y_fit.row(j) - id.y_model.row(j)).norm() / id.y_fit.row(j).norm();
  }
  return "";
}

// Step 2: the learning law, lifted on the identified model: Q, the task-space maps
// along the contour (C3/C4), the iteration operator. Not copyable: the operator points
// at the model, Q and the maps.
struct Lifted {
  LearningOptions<double> lo;
  int pad = 0;
  Eigen::SparseMatrix<double> q_lifted;
  bool task = false, newton = false;
  analysis::TaskMaps maps;
  std::vector<Eigen::Vector3d> tangent, normal;  // the path's unit tangent and principal normal
  analysis::IterationOperator<analysis::VaryingModel> op;
  Lifted() = default;
  Lifted(const Lifted&) = delete;
  Lifted& operator=(const Lifted&) = delete;
};

std::string lift(const Args& a, Identified& id, Lifted& l) {
  const int n = id.n;
  l.lo = learning_options<double>(a.opt.learning, id.rate);
  const Result<Biquad<double>> q = make_q_filter(l.lo.q_cutoff_hz, l.lo.q_zeta, id.rate);
  if (!q.ok()) return "Q: " + status_text(q.status());
  l.pad = suggested_pad(q.value(), 3.0, 256);
  l.q_lifted = analysis::lifted_q(q.value(), n, l.pad, l.lo.q_edge);
  if (l.q_lifted.nonZeros() == 0) return "Q could not be lifted";
  l.task = a.opt.controller != Controller::joint_ilc;
  l.newton = a.opt.controller == Controller::newton_ilc;
  l.tangent.resize(static_cast<std::size_t>(n));
  l.normal.resize(l.tangent.size());
  for (int k = 0; k < n; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    if (const Status s = forward_kinematics_jacobian(id.model, id.data, Vec6<double>(id.q_d[kk])); !s.ok()) {
      return "Jacobian at sample " + std::to_string(k) + ": " + status_text(s);
    }
    const PathPoint<double> r = id.ref->evaluate(id.ref->at_sample(k));
    const Eigen::Vector3d omega = contour::detail::reference_angular_velocity<double>(*id.ref, k);
    const analysis::Matrix6 pi = analysis::learning_projection(r.velocity, omega, l.newton);
    l.maps.forward.push_back(pi * id.data.jacobian);
    l.maps.inverse.push_back(id.data.jacobian.inverse());
    if (l.lo.time_shift_removal > 0) {
      l.maps.removal.push_back(analysis::Matrix6::Identity() -
                               l.lo.time_shift_removal * (analysis::Matrix6::Identity() - pi));
    }
    const double v = r.velocity.norm();
    l.tangent[kk] = v > 1e-9 ? Eigen::Vector3d(r.velocity / v) : Eigen::Vector3d::UnitX();
    Eigen::Vector3d acc = r.acceleration - l.tangent[kk] * l.tangent[kk].dot(r.acceleration);
    if (!(acc.norm() > 1e-9)) acc = l.tangent[kk].unitOrthogonal();
    l.normal[kk] = acc.normalized();
  }
  l.op.plant = &id.tv;
  l.op.q = &l.q_lifted;
  l.op.task = l.task ? &l.maps : nullptr;
  l.op.gain = l.lo.gain;
  l.op.lead = l.lo.lead;
  l.op.accumulated = l.lo.form == LearningForm::accumulated;
  return "";
}

// Step 2's figures: the spectral radius, and the largest singular value in the norm
// |W x| (task space weighs a rotation as orientation_weight metres per radian; 1: SI
// units as they are; the spectrum is A's) with where its vector and image peak.
struct Spectrum {
  analysis::SpectralEstimate rho;
  analysis::SingularPair top;
  Eigen::Index in_peak = 0, out_peak = 0;
};

Spectrum spectrum(const Args& a, const Identified& id, const Lifted& l) {
  Spectrum sp;
  sp.rho = analysis::spectral_radius(l.op, dof, id.n, a.steps, a.seed);
  analysis::WeightedOperator<analysis::IterationOperator<analysis::VaryingModel>> weighted{
      &l.op, Eigen::VectorXd::Ones(dof)};
  if (l.task) weighted.weight.tail(3).setConstant(a.orientation_weight);
  sp.top = analysis::top_singular_pair(weighted, dof, id.n, a.steps, a.seed);
  sp.top.input.colwise().norm().maxCoeff(&sp.in_peak);
  sp.top.output.colwise().norm().maxCoeff(&sp.out_peak);
  return sp;
}

std::string components(const Signal& x, Eigen::Index k) {
  std::string list;
  for (Eigen::Index r = 0; r < x.rows(); ++r) list += (r ? ", " : "") + std::to_string(x(r, k));
  return "[" + list + "]";
}

const char* const directions[] = {"normal", "binormal", "along-path", "orientation"};

// Step 3 at one frequency: for each task direction (normal, binormal, along-path,
// orientation), the worst learning gain along the contour.
void worst_task_gains(const Identified& id, const Lifted& l, double w, double qw, const Eigen::MatrixXcd& tw,
                      double worst[4]) {
  const int stride = std::max(1, id.n / 400);
  for (int k = 0; k < id.n; k += stride) {
    const auto kk = static_cast<std::size_t>(k);
    const Eigen::Matrix<std::complex<double>, 6, 6> g =
        l.maps.forward[kk].cast<std::complex<double>>() * tw * l.maps.inverse[kk].cast<std::complex<double>>();
    Eigen::Matrix<double, 6, 1> d[6];
    const Eigen::Vector3d b = l.tangent[kk].cross(l.normal[kk]);
    const Eigen::Vector3d axes[6] = {l.normal[kk], b, l.tangent[kk], Eigen::Vector3d::UnitX(),
                                     Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()};
    for (int i = 0; i < 6; ++i) {
      d[i].setZero();
      if (i < 3) d[i].head<3>() = axes[i]; else d[i].tail<3>() = axes[i];
      const std::complex<double> gd =
          (d[i].cast<std::complex<double>>().transpose() * g * d[i].cast<std::complex<double>>())(0);
      const int slot = i < 3 ? i : 3;
      // The time-shift removal scales the direction's Q by d^T (I - beta (I - Pi)) d.
      const double kept = l.maps.removal.empty() ? 1.0 : d[i].dot(l.maps.removal[kk] * d[i]);
      worst[slot] = std::max(worst[slot], analysis::learning_gain(gd, qw * kept, l.lo.gain, l.lo.lead, w,
                                                                  l.op.accumulated));
    }
  }
}

// Step 3: the frequency view, 0.1 Hz to Nyquist, log spaced: per joint, all joints at
// once (the largest singular value of the 6 x 6 symbol, which bounds the lifted
// operator's gain on long passes away from their ends), and per task direction.
struct Frequency {
  std::vector<double> hz;
  std::vector<Curve> curves;
};

Frequency frequency_view(const Identified& id, const Lifted& l) {
  Frequency fr;
  for (double f = 0.1; f < id.rate / 2; f *= 1.02) fr.hz.push_back(f);
  for (int j = 0; j < dof; ++j) fr.curves.push_back({"joint " + std::to_string(j + 1), {}});
  fr.curves.push_back({"joints (MIMO)", {}});
  if (l.task) {
    for (const char* d : directions) fr.curves.push_back({d, {}});
  }
  for (const double f : fr.hz) {
    const double w = 2 * contour::pi_v<double> * f / id.rate;
    const double qw = analysis::q_response(l.q_lifted, w);
    const Eigen::MatrixXcd tw = id.t.response(w);
    for (int j = 0; j < dof; ++j) {
      fr.curves[static_cast<std::size_t>(j)].value.push_back(
          analysis::learning_gain(tw(j, j), qw, l.lo.gain, l.lo.lead, w, l.op.accumulated));
    }
    const std::complex<double> z = l.lo.gain * std::polar(1.0, w * l.lo.lead);
    const Eigen::MatrixXcd ident = Eigen::MatrixXcd::Identity(dof, dof);
    const Eigen::MatrixXcd sym =
        l.op.accumulated ? Eigen::MatrixXcd(qw * (ident - z * tw)) : Eigen::MatrixXcd(ident - qw * z * tw);
    fr.curves[static_cast<std::size_t>(dof)].value.push_back(
        Eigen::JacobiSVD<Eigen::MatrixXcd>(sym).singularValues()(0));
    if (!l.task) continue;
    double worst[4] = {0, 0, 0, 0};
    worst_task_gains(id, l, w, qw, tw, worst);
    for (int i = 0; i < 4; ++i) fr.curves[static_cast<std::size_t>(dof + 1 + i)].value.push_back(worst[i]);
  }
  return fr;
}

// frequency.csv, markov.csv and fit.csv.
std::string write_tables(const std::string& out_dir, const Identified& id, const Frequency& fr) {
  FILE* csv = std::fopen((out_dir + "/frequency.csv").c_str(), "w");
  if (csv == nullptr) return "cannot write " + out_dir + "/frequency.csv";
  std::fprintf(csv, "hz");
  for (const Curve& c : fr.curves) std::fprintf(csv, ",%s", c.name.c_str());
  std::fprintf(csv, "\n");
  for (std::size_t i = 0; i < fr.hz.size(); ++i) {
    std::fprintf(csv, "%.6g", fr.hz[i]);
    for (const Curve& c : fr.curves) std::fprintf(csv, ",%.6g", c.value[i]);
    std::fprintf(csv, "\n");
  }
  std::fclose(csv);
  FILE* mk = std::fopen((out_dir + "/markov.csv").c_str(), "w");
  if (mk == nullptr) return "cannot write " + out_dir + "/markov.csv";
  std::fprintf(mk, "lag_s");
  for (int j = 0; j < dof; ++j) std::fprintf(mk, ",h%d%d", j + 1, j + 1);
  std::fprintf(mk, "\n");
  for (int i = 0; i < id.t.length(); ++i) {
    std::fprintf(mk, "%.6g", i / id.rate);
    for (int j = 0; j < dof; ++j) std::fprintf(mk, ",%.6g", id.t.h[static_cast<std::size_t>(i)](j, j));
    std::fprintf(mk, "\n");
  }
  std::fclose(mk);
  FILE* fit = std::fopen((out_dir + "/fit.csv").c_str(), "w");
  if (fit == nullptr) return "cannot write " + out_dir + "/fit.csv";
  std::fprintf(fit, "t");
  for (int j = 0; j < dof; ++j) std::fprintf(fit, ",du%d,dq%d,model%d", j + 1, j + 1, j + 1);
  std::fprintf(fit, "\n");
  for (int k = 0; k < id.n; ++k) {
    std::fprintf(fit, "%.6g", k / id.rate);
    for (int j = 0; j < dof; ++j) {
      std::fprintf(fit, ",%.6g,%.6g,%.6g", id.u_fit(j, k), id.y_fit(j, k), id.y_model(j, k));
    }
    std::fprintf(fit, "\n");
  }
  std::fclose(fit);
  return "";
}

std::string write_json(const Args& a, const Identified& id, const Lifted& l, const Spectrum& sp,
                       const Frequency& fr) {
  const ExperimentOptions& opt = a.opt;
  FILE* js = std::fopen((a.out_dir + "/analysis.json").c_str(), "w");
  if (js == nullptr) return "cannot write " + a.out_dir + "/analysis.json";
  std::fprintf(js, "{\n  \"case\": \"%s\",\n  \"controller\": \"%s\",\n  \"learning\": \"%s\",\n",
               opt.case_name.c_str(), controller_name(opt.controller), describe(opt.learning).c_str());
  std::fprintf(js, "  \"samples\": %d,\n  \"grid_rate_hz\": %.6g,\n  \"lead_samples\": %d,\n  \"q_pad_samples\": %d,\n",
               id.n, id.rate, l.lo.lead, l.pad);
  std::fprintf(js, "  \"markov_length\": %d,\n  \"pulse_amplitude_rad\": %.3g,\n  \"identification_passes\": %d,\n",
               id.t.length(), a.amplitude, id.passes);
  std::fprintf(js, "  \"pulse_spacing_samples\": %d,\n  \"model_fit_error_pct\": %.4g,\n", id.spacing, id.fit_pct);
  std::fprintf(js, "  \"model_fit_error_pct_per_joint\": [");
  for (int j = 0; j < dof; ++j) std::fprintf(js, "%s%.4g", j ? ", " : "", id.joint_fit_pct[static_cast<std::size_t>(j)]);
  std::fprintf(js, "],\n  \"time_invariant_fit_error_pct\": %.4g,\n", id.lti_fit_pct);
  std::fprintf(js, "  \"operator\": \"%s\",\n", l.op.accumulated ? "A = R Q (I - L Z_p G), on the correction"
                                                                 : "A = I - G R Q L Z_p, on the error (eq. 24)");
  std::fprintf(js, "  \"time_shift_removal\": %.6g,\n  \"orientation_weight_m_per_rad\": %.6g,\n",
               l.task ? static_cast<double>(l.lo.time_shift_removal) : 0.0, l.task ? a.orientation_weight : 1.0);
  std::fprintf(js, "  \"spectral_radius\": %.6g,\n  \"spectral_radius_ritz_residual\": %.3g,\n  \"krylov_steps\": %d,\n",
               sp.rho.radius, sp.rho.residual, sp.rho.steps);
  std::fprintf(js, "  \"max_singular_value\": %.6g,\n", sp.top.value);
  std::fprintf(js,
               "  \"max_singular_vector\": {\"input_peak_s\": %.4f, \"input_peak\": %s, \"output_peak_s\": %.4f, "
               "\"output_peak\": %s},\n",
               static_cast<double>(sp.in_peak) / id.rate, components(sp.top.input, sp.in_peak).c_str(),
               static_cast<double>(sp.out_peak) / id.rate, components(sp.top.output, sp.out_peak).c_str());
  std::fprintf(js, "  \"seed\": %llu,\n  \"frequency\": [\n", static_cast<unsigned long long>(a.seed));
  for (std::size_t i = 0; i < fr.curves.size(); ++i) {
    const Worst w = worst_of(fr.curves[i], fr.hz);
    std::fprintf(js, "    {\"name\": \"%s\", \"worst_value\": %.5g, \"worst_hz\": %.4g, \"bands_above_1_hz\": %s}%s\n",
                 fr.curves[i].name.c_str(), w.value, w.hz, json_bands(w).c_str(), i + 1 < fr.curves.size() ? "," : "");
  }
  std::fprintf(js, "  ]\n}\n");
  std::fclose(js);
  return "";
}

// frequency.png by gnuplot (a failure is reported; the data files stand).
void write_plot(const Args& a, const Lifted& l) {
  const std::string& out_dir = a.out_dir;
  const std::string script = out_dir + "/frequency.gp";
  FILE* g = std::fopen(script.c_str(), "w");
  if (g == nullptr) return;
  std::fprintf(g,
               "set terminal pngcairo size 1100,%d\nset output '%s/frequency.png'\nset datafile separator ','\n"
               "set logscale x\nset grid\nset key outside right\nset xlabel 'frequency (Hz)'\n"
               "set multiplot layout %d,1 title '%s, %s: %s'\n",
               l.task ? 900 : 500, out_dir.c_str(), l.task ? 2 : 1, a.opt.case_name.c_str(),
               controller_label(a.opt.controller), describe(a.opt.learning).c_str());
  std::fprintf(g, "set ylabel '%s'\nplot ", l.op.accumulated ? "|Q (1 - L z^p T_i)|" : "|1 - L Q z^p T_i|");
  for (int j = 0; j < dof; ++j) std::fprintf(g, "'%s/frequency.csv' u 1:%d w l t 'joint %d', ", out_dir.c_str(), j + 2, j + 1);
  std::fprintf(g, "'%s/frequency.csv' u 1:%d w l lw 2 t 'joints (MIMO)', ", out_dir.c_str(), dof + 2);
  std::fprintf(g, "1 w l dt 2 lc 'black' t '1'\n");
  if (l.task) {
    std::fprintf(g, "set ylabel 'task directions, worst along the contour'\nplot ");
    for (int i = 0; i < 4; ++i) {
      std::fprintf(g, "'%s/frequency.csv' u 1:%d w l t '%s', ", out_dir.c_str(), dof + i + 3, directions[i]);
    }
    std::fprintf(g, "1 w l dt 2 lc 'black' t '1'\n");
  }
  std::fprintf(g, "unset multiplot\n");
  std::fclose(g);
  const std::string command = "gnuplot '" + script + "' > '" + out_dir + "/plots.log' 2>&1";
  if (std::system(command.c_str()) != 0) {
    std::fprintf(stderr, "contour_analyze: gnuplot failed; see %s/plots.log (data files are written)\n",
                 out_dir.c_str());
  }
}

void print_summary(const Args& a, const Identified& id, const Lifted& l, const Spectrum& sp, const Frequency& fr,
                   double seconds) {
  const ExperimentOptions& opt = a.opt;
  std::printf("%s %s (%s)\n  model fit error %.3g %% (time-invariant average: %.3g %%; %d passes, Markov length %d)\n"
              "  spectral radius %.5f (Ritz residual %.2g, %d steps), largest singular value %.5f\n",
              opt.case_name.c_str(), controller_label(opt.controller), describe(opt.learning).c_str(), id.fit_pct,
              id.lti_fit_pct, id.passes, id.t.length(), sp.rho.radius, sp.rho.residual, sp.rho.steps, sp.top.value);
  std::printf("  its singular vector peaks at t = %.3f s %s, its image at t = %.3f s %s%s\n",
              static_cast<double>(sp.in_peak) / id.rate, components(sp.top.input, sp.in_peak).c_str(),
              static_cast<double>(sp.out_peak) / id.rate, components(sp.top.output, sp.out_peak).c_str(),
              l.task ? " ([m, m, m, rad, rad, rad], orientation weighted)" : " (rad, joints 1-6)");
  for (const Curve& c : fr.curves) {
    const Worst w = worst_of(c, fr.hz);
    std::printf("  %-12s worst %.4f at %.3g Hz, above 1 in %s\n", c.name.c_str(), w.value, w.hz, json_bands(w).c_str());
  }
  std::printf("  %s/analysis.json (%.1f s)\n", a.out_dir.c_str(), seconds);
}

int fail(const std::string& e) {
  std::fprintf(stderr, "contour_analyze: %s\n", e.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (const int rc = parse_args(argc, argv, a); rc != 0) return rc;
  const auto started = std::chrono::steady_clock::now();
  Identified id;
  if (std::string e = identify(a, id); !e.empty()) return fail(e);
  Lifted l;
  if (std::string e = lift(a, id, l); !e.empty()) return fail(e);
  const Spectrum sp = spectrum(a, id, l);
  const Frequency fr = frequency_view(id, l);
  std::error_code ec;
  std::filesystem::create_directories(a.out_dir, ec);
  if (ec) return fail("cannot create " + a.out_dir + ": " + ec.message());
  if (std::string e = write_tables(a.out_dir, id, fr); !e.empty()) return fail(e);
  if (std::string e = write_json(a, id, l, sp, fr); !e.empty()) return fail(e);
  if (a.plots) write_plot(a, l);
  print_summary(a, id, l, sp, fr,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
  return 0;
}
