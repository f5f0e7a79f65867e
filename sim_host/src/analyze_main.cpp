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
               "[--q-zeta Z] [--form increment|accumulated] [--q-edge reflect|zero] [--lead SECONDS] [--markov-length SECONDS] "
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

}  // namespace

int main(int argc, char** argv) {
  ExperimentOptions opt;
  opt.noise_scale = 0;
  opt.disturbance_scale = 0;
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
  bool plots = true, have_controller = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    std::string why;
    if (a == "--case" && has_value) {
      opt.case_name = argv[++i];
    } else if (a == "--controller" && has_value) {
      if (!parse_controller(argv[++i], opt.controller) || opt.controller == Controller::pid) {
        return usage("--controller is joint-ilc, ccilc or newton-ilc");
      }
      have_controller = true;
    } else if (a == "--out" && has_value) {
      out_dir = argv[++i];
    } else if (a == "--markov-length" && has_value) {
      markov_s = std::strtod(argv[++i], nullptr);
      if (!(markov_s > 0 && markov_s <= 5)) return usage("--markov-length is (0, 5] s");
    } else if (a == "--pulse-amplitude" && has_value) {
      amplitude = std::strtod(argv[++i], nullptr);
      if (!(amplitude > 0 && amplitude <= 0.1)) return usage("--pulse-amplitude is (0, 0.1] rad");
    } else if (a == "--pulse-spacing" && has_value) {
      spacing_s = std::strtod(argv[++i], nullptr);
      if (!(spacing_s > 0 && spacing_s <= 5)) return usage("--pulse-spacing is (0, 5] s");
    } else if (a == "--steps" && has_value) {
      steps = std::atoi(argv[++i]);
      if (steps < 2 || steps > 1000) return usage("--steps is 2..1000");
    } else if (a == "--orientation-weight" && has_value) {
      orientation_weight = std::strtod(argv[++i], nullptr);
      if (!(orientation_weight > 0 && orientation_weight <= 1e3)) return usage("--orientation-weight is (0, 1000] m/rad");
    } else if (a == "--seed" && has_value) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--no-plots") {
      plots = false;
    } else if (has_value && parse_learning_flag(a, argv[i + 1], opt.learning, why) != 0) {
      if (!why.empty()) return usage(why);
      ++i;
    } else {
      return usage("unknown or incomplete argument '" + a + "'");
    }
  }
  if (!have_controller || out_dir.empty()) return usage("--controller and --out are required");
  const auto started = std::chrono::steady_clock::now();
  const auto fail = [](const std::string& e) {
    std::fprintf(stderr, "contour_analyze: %s\n", e.c_str());
    return 1;
  };

  // The contour, q_d, and the deterministic closed loop.
  auto ref = std::make_unique<SampledReference<double, host_grid_capacity>>();
  if (std::string e = load_case(opt.case_name, opt.grid_rate_hz, *ref); !e.empty()) return fail(e);
  const int n = ref->size();
  const double rate = 1.0 / double(ref->dt());
  const SerialChain<double, dof> model = contour::racer3::model<double>();
  ChainData<double, dof> data;
  std::vector<LearningSample<double>> q_d(static_cast<std::size_t>(n));
  if (const Status s = joint_reference_by_ik(model, data, *ref, contour::racer3::contour_seed<double>(),
                                             IkOptions<double>{}, Span<LearningSample<double>>(q_d.data(), n));
      !s.ok()) {
    return fail("unreachable contour: " + status_text(s));
  }
  ClosedLoop<double, double, LogFormat::dense> loop(opt);
  const auto ticks = static_cast<std::int32_t>(std::lround(double(ref->dt()) * tick_rate_hz));
  if (std::string e = loop.setup(opt, Span<const LearningSample<double>>(q_d.data(), n), ticks); !e.empty()) {
    return fail(e);
  }
  int passes = 0;
  std::vector<LearningSample<double>> s_ref(q_d.size());
  std::string pass_error;
  const auto measured = [&](const Signal& du, double sign) {
    Signal y(dof, n);
    for (int k = 0; k < n; ++k) s_ref[static_cast<std::size_t>(k)] = q_d[static_cast<std::size_t>(k)] + sign * du.col(k);
    std::string e = loop.set_reference(Span<const LearningSample<double>>(s_ref.data(), n));
    if (e.empty()) e = loop.run_pass(passes++, [](const auto&...) {});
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

  const int length = std::max(2, static_cast<int>(std::lround(markov_s * rate)));
  const int first = std::max(1, static_cast<int>(std::lround(0.05 * rate)));
  // The time-invariant model: pulses every Markov length, their responses averaged. Or,
  // with --pulse-spacing, the time-varying one, whose columns are single pulses (a
  // pulse's response is not the sum of its parts where a joint crosses zero speed: the
  // friction's tanh saturates within an encoder count, so per-pulse columns fit worse
  // than their average; README, "Analysis").
  const int spacing = spacing_s > 0 ? std::max(1, static_cast<int>(std::lround(spacing_s * rate))) : length;
  analysis::VaryingModel tv;
  if (spacing_s > 0) {
    tv = analysis::identify_varying(response, dof, n, length, spacing, amplitude, first);
  } else {
    tv.local.push_back(analysis::identify_markov(response, dof, n, length, amplitude, first));
    tv.nearest.assign(static_cast<std::size_t>(n), 0);
  }
  if (!pass_error.empty()) return fail(pass_error);
  if (tv.length() == 0) return fail("the contour is shorter than one Markov window (--markov-length)");
  const analysis::MarkovModel t = tv.average();
  const Result<Biquad<double>> excitation_filter = make_q_filter(10.0, 0.7, rate);
  Signal u_fit = analysis::smooth_excitation(dof, n, amplitude, seed, excitation_filter.value());
  // Tapered in over the first 0.1 s: every pass starts at rest at q_d[0], so a
  // correction at sample 0 would be an initial-state step, not an input the model sees.
  const int taper = std::min(n, static_cast<int>(std::lround(0.1 * rate)));
  for (int k = 0; k < taper; ++k) u_fit.col(k) *= 0.5 * (1 - std::cos(contour::pi_v<double> * k / taper));
  const Signal y_fit = response(u_fit);
  if (!pass_error.empty()) return fail(pass_error);
  // The model's prediction of the pass it was not fitted on, once: the fit errors
  // (overall, per joint) and fit.csv come from it.
  const Signal y_model = tv.apply(u_fit);
  const double fit_pct = y_fit.norm() > 0 ? 100.0 * (y_fit - y_model).norm() / y_fit.norm() : 0.0;
  const double lti_fit_pct = analysis::fit_error_pct(t, u_fit, y_fit);
  std::vector<double> joint_fit_pct(dof);
  for (int j = 0; j < dof; ++j) {
    joint_fit_pct[static_cast<std::size_t>(j)] = 100.0 * (y_fit.row(j) - y_model.row(j)).norm() / y_fit.row(j).norm();
  }

  // The learning law, lifted.
  const LearningOptions<double> lo = learning_options<double>(opt.learning, rate);
  const Result<Biquad<double>> q = make_q_filter(lo.q_cutoff_hz, lo.q_zeta, rate);
  if (!q.ok()) return fail("Q: " + status_text(q.status()));
  const int pad = suggested_pad(q.value(), 3.0, 256);
  const Eigen::SparseMatrix<double> q_lifted = analysis::lifted_q(q.value(), n, pad, lo.q_edge);
  if (q_lifted.nonZeros() == 0) return fail("Q could not be lifted");
  const bool task = opt.controller != Controller::joint_ilc;
  const bool newton = opt.controller == Controller::newton_ilc;
  analysis::TaskMaps maps;
  std::vector<Eigen::Vector3d> tangent(static_cast<std::size_t>(n)), normal(tangent.size());
  for (int k = 0; k < n; ++k) {
    if (const Status s = forward_kinematics_jacobian(model, data, Vec6<double>(q_d[static_cast<std::size_t>(k)])); !s.ok()) {
      return fail("Jacobian at sample " + std::to_string(k) + ": " + status_text(s));
    }
    const PathPoint<double> r = ref->evaluate(ref->at_sample(k));
    const Eigen::Vector3d omega = contour::detail::reference_angular_velocity<double>(*ref, k);
    const analysis::Matrix6 pi = analysis::learning_projection(r.velocity, omega, newton);
    maps.forward.push_back(pi * data.jacobian);
    maps.inverse.push_back(data.jacobian.inverse());
    if (lo.time_shift_removal > 0) {
      maps.removal.push_back(analysis::Matrix6::Identity() - lo.time_shift_removal * (analysis::Matrix6::Identity() - pi));
    }
    const double v = r.velocity.norm();
    tangent[static_cast<std::size_t>(k)] = v > 1e-9 ? Eigen::Vector3d(r.velocity / v) : Eigen::Vector3d::UnitX();
    Eigen::Vector3d a = r.acceleration - tangent[static_cast<std::size_t>(k)] * tangent[static_cast<std::size_t>(k)].dot(r.acceleration);
    if (!(a.norm() > 1e-9)) a = tangent[static_cast<std::size_t>(k)].unitOrthogonal();
    normal[static_cast<std::size_t>(k)] = a.normalized();
  }
  analysis::IterationOperator<analysis::VaryingModel> op;
  op.plant = &tv;
  op.q = &q_lifted;
  op.task = task ? &maps : nullptr;
  op.gain = lo.gain;
  op.lead = lo.lead;
  op.accumulated = lo.form == LearningForm::accumulated;
  const analysis::SpectralEstimate rho = analysis::spectral_radius(op, dof, n, steps, seed);
  // The singular values in the norm |W x|: task space weighs a rotation as
  // orientation_weight metres per radian (1: SI units as they are); the spectrum is A's.
  analysis::WeightedOperator<analysis::IterationOperator<analysis::VaryingModel>> weighted{
      &op, Eigen::VectorXd::Ones(dof)};
  if (task) weighted.weight.tail(3).setConstant(orientation_weight);
  const analysis::SingularPair top = analysis::top_singular_pair(weighted, dof, n, steps, seed);
  const double sigma = top.value;
  // Where it comes from: the sample the singular vector peaks at, and where its image does.
  Eigen::Index in_peak = 0, out_peak = 0;
  top.input.colwise().norm().maxCoeff(&in_peak);
  top.output.colwise().norm().maxCoeff(&out_peak);
  const auto components = [](const Signal& x, Eigen::Index k) {
    std::string list;
    for (Eigen::Index r = 0; r < x.rows(); ++r) list += (r ? ", " : "") + std::to_string(x(r, k));
    return "[" + list + "]";
  };
  // The frequency view, 0.1 Hz to Nyquist, log spaced.
  std::vector<double> hz;
  for (double f = 0.1; f < rate / 2; f *= 1.02) hz.push_back(f);
  std::vector<Curve> curves;
  for (int j = 0; j < dof; ++j) curves.push_back({"joint " + std::to_string(j + 1), {}});
  // All joints at once: the largest singular value of the 6 x 6 symbol, which bounds
  // the lifted operator's gain on long passes away from their ends.
  curves.push_back({"joints (MIMO)", {}});
  const char* directions[] = {"normal", "binormal", "along-path", "orientation"};
  if (task) {
    for (const char* d : directions) curves.push_back({d, {}});
  }
  const int stride = std::max(1, n / 400);
  for (const double f : hz) {
    const double w = 2 * contour::pi_v<double> * f / rate;
    const double qw = analysis::q_response(q_lifted, w);
    const Eigen::MatrixXcd tw = t.response(w);
    for (int j = 0; j < dof; ++j) {
      curves[static_cast<std::size_t>(j)].value.push_back(
          analysis::learning_gain(tw(j, j), qw, lo.gain, lo.lead, w, op.accumulated));
    }
    {
      const std::complex<double> z = lo.gain * std::polar(1.0, w * lo.lead);
      const Eigen::MatrixXcd ident = Eigen::MatrixXcd::Identity(dof, dof);
      const Eigen::MatrixXcd sym = op.accumulated ? Eigen::MatrixXcd(qw * (ident - z * tw)) : Eigen::MatrixXcd(ident - qw * z * tw);
      curves[static_cast<std::size_t>(dof)].value.push_back(Eigen::JacobiSVD<Eigen::MatrixXcd>(sym).singularValues()(0));
    }
    if (!task) continue;
    double worst[4] = {0, 0, 0, 0};
    for (int k = 0; k < n; k += stride) {
      const auto kk = static_cast<std::size_t>(k);
      const Eigen::Matrix<std::complex<double>, 6, 6> g =
          maps.forward[kk].cast<std::complex<double>>() * tw * maps.inverse[kk].cast<std::complex<double>>();
      Eigen::Matrix<double, 6, 1> d[6];
      const Eigen::Vector3d b = tangent[kk].cross(normal[kk]);
      const Eigen::Vector3d axes[6] = {normal[kk], b, tangent[kk], Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                       Eigen::Vector3d::UnitZ()};
      for (int i = 0; i < 6; ++i) {
        d[i].setZero();
        if (i < 3) d[i].head<3>() = axes[i]; else d[i].tail<3>() = axes[i];
        const std::complex<double> gd = (d[i].cast<std::complex<double>>().transpose() * g * d[i].cast<std::complex<double>>())(0);
        const int slot = i < 3 ? i : 3;
        // The time-shift removal scales the direction's Q by d^T (I - beta (I - Pi)) d.
        const double kept = maps.removal.empty() ? 1.0 : d[i].dot(maps.removal[kk] * d[i]);
        worst[slot] = std::max(worst[slot], analysis::learning_gain(gd, qw * kept, lo.gain, lo.lead, w, op.accumulated));
      }
    }
    for (int i = 0; i < 4; ++i) curves[static_cast<std::size_t>(dof + 1 + i)].value.push_back(worst[i]);
  }

  // Files.
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return fail("cannot create " + out_dir + ": " + ec.message());
  FILE* csv = std::fopen((out_dir + "/frequency.csv").c_str(), "w");
  if (csv == nullptr) return fail("cannot write " + out_dir + "/frequency.csv");
  std::fprintf(csv, "hz");
  for (const Curve& c : curves) std::fprintf(csv, ",%s", c.name.c_str());
  std::fprintf(csv, "\n");
  for (std::size_t i = 0; i < hz.size(); ++i) {
    std::fprintf(csv, "%.6g", hz[i]);
    for (const Curve& c : curves) std::fprintf(csv, ",%.6g", c.value[i]);
    std::fprintf(csv, "\n");
  }
  std::fclose(csv);
  FILE* mk = std::fopen((out_dir + "/markov.csv").c_str(), "w");
  if (mk == nullptr) return fail("cannot write " + out_dir + "/markov.csv");
  std::fprintf(mk, "lag_s");
  for (int j = 0; j < dof; ++j) std::fprintf(mk, ",h%d%d", j + 1, j + 1);
  std::fprintf(mk, "\n");
  for (int i = 0; i < t.length(); ++i) {
    std::fprintf(mk, "%.6g", i / rate);
    for (int j = 0; j < dof; ++j) std::fprintf(mk, ",%.6g", t.h[static_cast<std::size_t>(i)](j, j));
    std::fprintf(mk, "\n");
  }
  std::fclose(mk);

  FILE* fit = std::fopen((out_dir + "/fit.csv").c_str(), "w");
  if (fit == nullptr) return fail("cannot write " + out_dir + "/fit.csv");
  std::fprintf(fit, "t");
  for (int j = 0; j < dof; ++j) std::fprintf(fit, ",du%d,dq%d,model%d", j + 1, j + 1, j + 1);
  std::fprintf(fit, "\n");
  for (int k = 0; k < n; ++k) {
    std::fprintf(fit, "%.6g", k / rate);
    for (int j = 0; j < dof; ++j) std::fprintf(fit, ",%.6g,%.6g,%.6g", u_fit(j, k), y_fit(j, k), y_model(j, k));
    std::fprintf(fit, "\n");
  }
  std::fclose(fit);

  FILE* js = std::fopen((out_dir + "/analysis.json").c_str(), "w");
  if (js == nullptr) return fail("cannot write " + out_dir + "/analysis.json");
  std::fprintf(js, "{\n  \"case\": \"%s\",\n  \"controller\": \"%s\",\n  \"learning\": \"%s\",\n",
               opt.case_name.c_str(), controller_name(opt.controller), describe(opt.learning).c_str());
  std::fprintf(js, "  \"samples\": %d,\n  \"grid_rate_hz\": %.6g,\n  \"lead_samples\": %d,\n  \"q_pad_samples\": %d,\n", n,
               rate, lo.lead, pad);
  std::fprintf(js, "  \"markov_length\": %d,\n  \"pulse_amplitude_rad\": %.3g,\n  \"identification_passes\": %d,\n",
               t.length(), amplitude, passes);
  std::fprintf(js, "  \"pulse_spacing_samples\": %d,\n  \"model_fit_error_pct\": %.4g,\n", spacing, fit_pct);
  std::fprintf(js, "  \"model_fit_error_pct_per_joint\": [");
  for (int j = 0; j < dof; ++j) std::fprintf(js, "%s%.4g", j ? ", " : "", joint_fit_pct[static_cast<std::size_t>(j)]);
  std::fprintf(js, "],\n  \"time_invariant_fit_error_pct\": %.4g,\n", lti_fit_pct);
  std::fprintf(js, "  \"operator\": \"%s\",\n", op.accumulated ? "A = R Q (I - L Z_p G), on the correction"
                                                               : "A = I - G R Q L Z_p, on the error (eq. 24)");
  std::fprintf(js, "  \"time_shift_removal\": %.6g,\n  \"orientation_weight_m_per_rad\": %.6g,\n",
               task ? static_cast<double>(lo.time_shift_removal) : 0.0, task ? orientation_weight : 1.0);
  std::fprintf(js, "  \"spectral_radius\": %.6g,\n  \"spectral_radius_ritz_residual\": %.3g,\n  \"krylov_steps\": %d,\n",
               rho.radius, rho.residual, rho.steps);
  std::fprintf(js, "  \"max_singular_value\": %.6g,\n", sigma);
  std::fprintf(js,
               "  \"max_singular_vector\": {\"input_peak_s\": %.4f, \"input_peak\": %s, \"output_peak_s\": %.4f, "
               "\"output_peak\": %s},\n",
               static_cast<double>(in_peak) / rate, components(top.input, in_peak).c_str(),
               static_cast<double>(out_peak) / rate, components(top.output, out_peak).c_str());
  std::fprintf(js, "  \"seed\": %llu,\n  \"frequency\": [\n", static_cast<unsigned long long>(seed));
  for (std::size_t i = 0; i < curves.size(); ++i) {
    const Worst w = worst_of(curves[i], hz);
    std::fprintf(js, "    {\"name\": \"%s\", \"worst_value\": %.5g, \"worst_hz\": %.4g, \"bands_above_1_hz\": %s}%s\n",
                 curves[i].name.c_str(), w.value, w.hz, json_bands(w).c_str(), i + 1 < curves.size() ? "," : "");
  }
  std::fprintf(js, "  ]\n}\n");
  std::fclose(js);

  if (plots) {
    const std::string script = out_dir + "/frequency.gp";
    FILE* g = std::fopen(script.c_str(), "w");
    if (g != nullptr) {
      std::fprintf(g,
                   "set terminal pngcairo size 1100,%d\nset output '%s/frequency.png'\nset datafile separator ','\n"
                   "set logscale x\nset grid\nset key outside right\nset xlabel 'frequency (Hz)'\n"
                   "set multiplot layout %d,1 title '%s, %s: %s'\n",
                   task ? 900 : 500, out_dir.c_str(), task ? 2 : 1, opt.case_name.c_str(),
                   controller_label(opt.controller), describe(opt.learning).c_str());
      std::fprintf(g, "set ylabel '%s'\nplot ", op.accumulated ? "|Q (1 - L z^p T_i)|" : "|1 - L Q z^p T_i|");
      for (int j = 0; j < dof; ++j) std::fprintf(g, "'%s/frequency.csv' u 1:%d w l t 'joint %d', ", out_dir.c_str(), j + 2, j + 1);
      std::fprintf(g, "'%s/frequency.csv' u 1:%d w l lw 2 t 'joints (MIMO)', ", out_dir.c_str(), dof + 2);
      std::fprintf(g, "1 w l dt 2 lc 'black' t '1'\n");
      if (task) {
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
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  std::printf("%s %s (%s)\n  model fit error %.3g %% (time-invariant average: %.3g %%; %d passes, Markov length %d)\n"
              "  spectral radius %.5f (Ritz residual %.2g, %d steps), largest singular value %.5f\n",
              opt.case_name.c_str(), controller_label(opt.controller), describe(opt.learning).c_str(), fit_pct,
              lti_fit_pct, passes,
              t.length(), rho.radius, rho.residual, rho.steps, sigma);
  std::printf("  its singular vector peaks at t = %.3f s %s, its image at t = %.3f s %s%s\n",
              static_cast<double>(in_peak) / rate, components(top.input, in_peak).c_str(),
              static_cast<double>(out_peak) / rate, components(top.output, out_peak).c_str(),
              task ? " ([m, m, m, rad, rad, rad], orientation weighted)" : " (rad, joints 1-6)");
  for (const Curve& c : curves) {
    const Worst w = worst_of(c, hz);
    std::printf("  %-12s worst %.4f at %.3g Hz, above 1 in %s\n", c.name.c_str(), w.value, w.hz, json_bands(w).c_str());
  }
  std::printf("  %s/analysis.json (%.1f s)\n", out_dir.c_str(), seconds);
  return 0;
}
