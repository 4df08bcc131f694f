#pragma once
// Internal to export_c.cpp: the C text of the exported controller, with the placeholders
// that ExportController fills in. Not installed.

namespace piezotune::export_c_detail {

// The header: the API and the state. @P@ is the prefix, @G@ its upper case, @N@ the
// number of columns, @L@ the model's linear states (kMaxLinearStates, the size of the
// constants' Phi), @H@ the reference history an aligned compensation needs.
inline constexpr const char* kHeader = R"(#ifndef @G@_H_
#define @G@_H_

#ifdef __cplusplus
extern "C" {
#endif

#define @G@_NUM_COLUMNS @N@
#define @G@_MAX_LINEAR_STATES @L@ /* x, x', the creep elements */
#define @G@_HISTORY @H@         /* references kept for an aligned delay compensation */
#define @G@_MAX_HARMONICS @K@   /* the internal model of the period: harmonics at most */

/* Everything one controller carries from sample to sample. Set it up with @P@_init. */
typedef struct @P@_state {
  int column;                   /* index into the exported columns */
  long samples;                 /* samples run since @P@_init */
  double x1_hat, x2_hat;        /* observer: position [m], velocity [m/s] */
  double theta_hat;             /* adaptation [m] */
  /* The internal model of the period: coefficients p_i, q_i [m] and (cos, sin)(i w t_k). */
  double hp[@G@_MAX_HARMONICS], hq[@G@_MAX_HARMONICS], hc[@G@_MAX_HARMONICS], hs[@G@_MAX_HARMONICS];
  double q[@G@_MAX_LINEAR_STATES]; /* the controller's model: x, x', creep [m, m/s, m] */
  double h;                     /* its Bouc-Wen state h_hat [m] */
  double v_prev;                /* the voltage applied over the previous sample [V] */
  double u_cmd;                 /* the last command before the amplifier limit [V] */
  double z;                     /* the last backstepping error z [m/s] */
  int fault;                    /* 1 once a command was not finite (0 V is applied) */
  double xd_history[@G@_HISTORY], xd_dot_history[@G@_HISTORY]; /* newest first */
} @P@_state;

/* The column's index, or -1 if no column has that name. */
int @P@_column_index(const char *name);
/* The column's name, or 0 for an index out of range. */
const char *@P@_column_name(int column);
/* The controller sample time Ts [s] and the amplifier range [V] of a column. */
double @P@_sample_time(int column);
double @P@_u_min(int column);
double @P@_u_max(int column);
/* The delay d_c [samples] an aligned compensation assumes (0: none). */
double @P@_compensated_delay(int column);

/* sizeof(@P@_state), for callers that allocate it themselves (a foreign-function interface). */
int @P@_state_size(void);

/* Rest: observer, adaptation and model at zero, no reference history; the internal model
   of the period at zero with its phase at 0 (t = 0 is this call). */
void @P@_init(@P@_state *s, int column);

/* One controller sample at t_k: y_k [m], the reference xd(t_k) [m] and its first two
   derivatives [m/s, m/s^2]. Returns the voltage to apply over [t_k, t_k+1), limited to
   the amplifier's range; the command before the limit is s->u_cmd. */
double @P@_step(@P@_state *s, double y, double xd, double xd_dot, double xd_ddot);

/* The same with the feedback reference given: xd_fb = xd(t_k - d_c Ts) and its rate, for
   a column with aligned delay compensation (for the others pass xd and xd_dot). */
double @P@_step_at(@P@_state *s, double y, double xd, double xd_dot, double xd_ddot, double xd_fb,
                   double xd_fb_dot);

#ifdef __cplusplus
}
#endif

#endif /* @G@_H_ */
)";

// The source: the columns' constants, then the sample. Each line of the sample is the
// C form of a line of the C++ templates it names, in the same order of operations.
inline constexpr const char* kSourceCode = R"(
static int @P@_valid(int column) { return column >= 0 && column < @G@_NUM_COLUMNS; }

int @P@_column_index(const char *name) {
  int i;
  for (i = 0; i < @G@_NUM_COLUMNS; ++i) {
    const char *a = @P@_columns[i].name, *b = name;
    while (*a != '\0' && *a == *b) {
      ++a;
      ++b;
    }
    if (*a == *b) return i;
  }
  return -1;
}

const char *@P@_column_name(int column) { return @P@_valid(column) ? @P@_columns[column].name : 0; }
double @P@_sample_time(int column) { return @P@_valid(column) ? @P@_columns[column].ts : 0.0; }
double @P@_u_min(int column) { return @P@_valid(column) ? @P@_columns[column].u_min : 0.0; }
double @P@_u_max(int column) { return @P@_valid(column) ? @P@_columns[column].u_max : 0.0; }
double @P@_compensated_delay(int column) { return @P@_valid(column) ? @P@_columns[column].shift : 0.0; }

int @P@_state_size(void) { return (int)sizeof(@P@_state); }

void @P@_init(@P@_state *s, int column) {
  int i;
  s->column = @P@_valid(column) ? column : 0;
  s->samples = 0;
  s->x1_hat = s->x2_hat = s->theta_hat = 0.0;
  for (i = 0; i < @G@_MAX_LINEAR_STATES; ++i) s->q[i] = 0.0;
  for (i = 0; i < @G@_MAX_HARMONICS; ++i) {
    s->hp[i] = s->hq[i] = s->hs[i] = 0.0;
    s->hc[i] = 1.0;
  }
  s->h = s->v_prev = s->u_cmd = s->z = 0.0;
  s->fault = 0;
  for (i = 0; i < @G@_HISTORY; ++i) s->xd_history[i] = s->xd_dot_history[i] = 0.0;
}

/* Ops<double>::Clamp: NaN passes through. */
static double @P@_clamp(double v, double lo, double hi) { return v < lo ? lo : hi < v ? hi : v; }

/* The simulator's exp, log1p and tanh (include/piezotune/model/portable_math.hpp), the
   same operations in the same order, so the target computes what the simulator computed
   instead of what its libm does (build without FMA contraction, -ffp-contract=off, to
   keep it so on a target with FMA). @P@_pt holds their coefficients, exactly. */
/* detail::Nearest: to the nearest integer for |x| < 2^51 */
static double @P@_nearest(double x) { return (x + 0x1.8p52) - 0x1.8p52; }

static double @P@_pow2(double k) { /* Ops<double>::Pow2: 2^k, k integral in [-1022, 1023] */
  const double t = k + (0x1p52 + 1023.0);
  uint64_t bits;
  double r;
  memcpy(&bits, &t, sizeof bits);
  bits <<= 52;
  memcpy(&r, &bits, sizeof r);
  return r;
}

static double @P@_split_exponent(double x, double *e) { /* Ops<double>::SplitExponent */
  uint64_t bits, t;
  double r;
  memcpy(&bits, &x, sizeof bits);
  t = (bits >> 52) | 0x4330000000000000ULL;
  memcpy(&r, &t, sizeof r);
  *e = r - (0x1p52 + 1022.0);
  t = (bits & 0x000FFFFFFFFFFFFFULL) | 0x3FE0000000000000ULL;
  memcpy(&r, &t, sizeof r);
  return r;
}

static double @P@_expm1_series(double r) { /* detail::Expm1Series: Estrin's scheme */
  const double *c = @P@_pt.inverse_factorial;
  const double r2 = r * r, r4 = r2 * r2, r8 = r4 * r4;
  const double p0 = c[1] + c[2] * r, p1 = c[3] + c[4] * r, p2 = c[5] + c[6] * r;
  const double p3 = c[7] + c[8] * r, p4 = c[9] + c[10] * r, p5 = c[11] + c[12] * r;
  const double q0 = p0 + p1 * r2, q1 = p2 + p3 * r2, q2 = p4 + p5 * r2;
  const double s0 = q0 + q1 * r4, s1 = q2 + c[13] * r4;
  return r * (s0 + s1 * r8);
}

static double @P@_reduce_ln2(double x, double *k) {
  *k = @P@_nearest(x * @P@_pt.log2e);
  return (x - *k * @P@_pt.ln2_hi) - *k * @P@_pt.ln2_lo;
}

static double @P@_exp(double x) {
  double k, r, p, k1;
  r = @P@_reduce_ln2(@P@_clamp(x, -746.0, 710.0), &k);
  p = @P@_expm1_series(r);
  k1 = @P@_nearest(k * 0.5);
  return ((1.0 + p) * @P@_pow2(k1)) * @P@_pow2(k - k1);
}

static double @P@_atanh_series(double t) { /* detail::AtanhSeries: Estrin's scheme */
  const double *c = @P@_pt.atanh;
  const double t2 = t * t, t4 = t2 * t2, t8 = t4 * t4;
  const double p0 = c[1] + c[2] * t, p1 = c[3] + c[4] * t, p2 = c[5] + c[6] * t;
  const double p3 = c[7] + c[8] * t, p4 = c[9] + c[10] * t;
  const double q0 = p0 + p1 * t2, q1 = p2 + p3 * t2;
  return t * ((q0 + q1 * t4) + p4 * t8);
}

static double @P@_log(double x) {
  const int subnormal = x < 0x1p-1022;
  double e, m, f, s, t, q, y;
  m = @P@_split_exponent(subnormal ? x * 0x1p54 : x, &e);
  e = subnormal ? e - 54.0 : e;
  if (m < @P@_pt.sqrt_half) {
    m = m + m;
    e = e - 1.0;
  }
  f = m - 1.0;
  s = f / (m + 1.0);
  t = s * s;
  q = @P@_atanh_series(t);
  y = e * @P@_pt.ln2_hi + (f - (s * (f - (q + q)) - e * @P@_pt.ln2_lo));
  if (x == 0.0) y = -HUGE_VAL;
  if (x == HUGE_VAL) y = x;
  return x < 0.0 || x != x ? NAN : y;
}

static double @P@_log1p(double x) {
  const double u = 1.0 + x;
  const double d = u - 1.0;
  const double y = d == 0.0 ? x : @P@_log(u) * (x / d);
  return u == HUGE_VAL ? u : y;
}

static double @P@_tanh(double x) {
  double a = -2.0 * fabs(x), k, r, p, s, e, t;
  const double x2 = x * x;
  if (fabs(x) < 0x1p-10) /* the series below 2^-10 */
    return x == 0.0 ? x : x + x * x2 * (@P@_pt.tanh_series[0] + x2 * @P@_pt.tanh_series[1]);
  a = a < -40.0 ? -40.0 : a; /* Ops::Max */
  r = @P@_reduce_ln2(a, &k);
  p = @P@_expm1_series(r);
  s = @P@_pow2(k);
  e = s * p + (s - 1.0);
  t = -e / (2.0 + e);
  return x < 0.0 ? -t : (0.0 < x ? t : x);
}

/* BoucWenJump (model/bouc_wen.hpp), the scalar path. */
static double @P@_bouc_wen_jump(double h0, double dv, double A, double B, double C) {
  double s, w, k, h_inf, k_back, h_inf_back, w0, e, h;
  if (dv == 0.0) return h0;
  s = dv > 0.0 ? 1.0 : -1.0;
  w = s * dv;
  k = B + C;
  h_inf = s * A / k;
  if (!(h0 * s < 0.0)) return h_inf + (h0 - h_inf) * @P@_exp(-k * w);
  k_back = B - C;
  h_inf_back = s * A / k_back;
  e = @P@_exp(-k_back * w);
  h = h_inf_back + (h0 - h_inf_back) * e;
  if (!(h * s > 0.0)) return h; /* still on the branch it started on */
  w0 = @P@_log1p(-h0 / h_inf_back) / k_back;
  e = @P@_exp(-k * (w - w0 < 0.0 ? 0.0 : w - w0)); /* Ops::Max */
  return h_inf * (1.0 - e);
}

/* PlantUpdate::Step (model/discrete_plant.hpp) of the controller's model. */
static void @P@_model_step(const @P@_column *c, @P@_state *s, double v) {
  double next[@G@_MAX_LINEAR_STATES];
  int i, j;
  s->h = @P@_bouc_wen_jump(s->h, v - s->v_prev, c->bw_A, c->bw_B, c->bw_C);
  for (i = 0; i < c->n; ++i) {
    double sum = c->gamma_v[i] * v + c->gamma_h[i] * s->h;
    for (j = 0; j < c->n; ++j) sum += c->phi[i][j] * s->q[j];
    next[i] = sum;
  }
  for (i = 0; i < c->n; ++i) s->q[i] = next[i];
  s->v_prev = v;
}

/* ObserverSample (observer/super_twisting.hpp) over one sample with y, v and m held. */
static void @P@_observer(const @P@_column *c, @P@_state *s, double y, double v, double m) {
  const double dt = c->dt;
  const double r = -y + c->obs_dp * v + m;
  int i;
  if (c->implicit) {
    for (i = 0; i < c->substeps; ++i) {
      const double p = c->g * (s->x2_hat + dt * r * c->inv_a);
      const double e0 = y - s->x1_hat - dt * p;
      const double dtq = dt * c->q;
      const int on_surface = fabs(e0) <= dtq;
      double e_next = 0.0;
      double sigma = c->q > 0.0 ? e0 / dtq : 0.0;
      if (!on_surface) {
        const double sign = e0 > 0.0 ? 1.0 : -1.0;
        const double rhs = fabs(e0) - dtq;
        const double hb = dt * c->beta;
        const double root = 0.5 * (-hb + sqrt(hb * hb + 4.0 * rhs));
        e_next = sign * root * root;
        sigma = sign;
      }
      s->x1_hat = y - e_next;
      s->x2_hat = p + c->q * sigma;
    }
  } else {
    for (i = 0; i < c->substeps; ++i) {
      const double e = y - s->x1_hat;
      const double sign_e = (e > 0.0 ? 1.0 : 0.0) - (e < 0.0 ? 1.0 : 0.0);
      const double x1_rate = s->x2_hat + c->beta * sqrt(fabs(e)) * sign_e;
      const double x2_rate = c->inv_a * (r - c->obs_b * s->x2_hat) + c->alpha * sign_e;
      s->x1_hat += dt * x1_rate;
      s->x2_hat += dt * x2_rate;
    }
  }
}

double @P@_step_at(@P@_state *s, double y, double xd, double xd_dot, double xd_ddot, double xd_fb,
                   double xd_fb_dot) {
  const @P@_column *c = &@P@_columns[s->column];
  double xi1, xi2, s1, z, k, n = 0.0, f, u, v, m = 0.0, theta = s->theta_hat;
  int i;
  /* AdaptiveTerm (control/bounded_backstepping.hpp): theta_hat, plus the internal model's theta_h */
  if (c->harmonics > 0) {
    double sum = s->hp[0] * s->hc[0] + s->hq[0] * s->hs[0];
    for (i = 1; i < c->harmonics; ++i) sum = sum + (s->hp[i] * s->hc[i] + s->hq[i] * s->hs[i]);
    theta = s->theta_hat + sum;
  }
  /* ControlLaw */
  xi1 = y - xd_fb;
  xi2 = s->x2_hat - xd_fb_dot;
  s1 = @P@_tanh(xi1);
  z = xi2 + c->lambda1 * s1;
  k = c->lyapunov ? c->lambda1 * (1.0 - s1 * s1) * xi2 + s1 + c->lambda2 * z
                  : c->lambda1 * (z + c->lambda1 * s1) + s1 + c->lambda2 * z;
  if (c->nominal == 1) n = y + c->ctl_b * s->x2_hat;
  if (c->nominal == 2) n = xd + c->ctl_b * xd_dot;
  f = c->feedforward ? s->h : 0.0;
  u = c->inv_dp * (-theta + n + f + c->ctl_a * (xd_ddot - k));
  /* UpdateTheta */
  s->theta_hat = @P@_clamp(s->theta_hat + c->gamma_ts * z, -c->theta_max, c->theta_max);
  /* UpdateHarmonics: the coefficients along the advanced regressor, then the phase to t_k+1 */
  {
    const double gz = c->harmonic_gain_ts * z;
    for (i = 0; i < c->harmonics; ++i) {
      const double along_cos = s->hc[i] * c->cos_phase[i] - s->hs[i] * c->sin_phase[i];
      const double along_sin = s->hs[i] * c->cos_phase[i] + s->hc[i] * c->sin_phase[i];
      const double cos_next = s->hc[i] * c->cos_step[i] - s->hs[i] * c->sin_step[i];
      s->hp[i] = @P@_clamp(s->hp[i] + gz * along_cos, -c->harmonic_max, c->harmonic_max);
      s->hq[i] = @P@_clamp(s->hq[i] + gz * along_sin, -c->harmonic_max, c->harmonic_max);
      s->hs[i] = s->hs[i] * c->cos_step[i] + s->hc[i] * c->sin_step[i];
      s->hc[i] = cos_next;
    }
  }
  s->u_cmd = u;
  s->z = z;
  /* Saturate: the amplifier's range; a command that is not finite applies 0 V. */
  if (!isfinite(u)) {
    s->fault = 1;
    v = 0.0;
  } else {
    v = @P@_clamp(u, c->u_min, c->u_max);
  }
  /* Advance: the model follows v_k, then the observer integrates to t_k+1. */
  if (c->track_model) {
    double creep = 0.0;
    for (i = 2; i < c->n; ++i) creep += s->q[i];
    @P@_model_step(c, s, v);
    m = -s->h + creep;
  }
  @P@_observer(c, s, y, v, c->model_based ? m : 0.0);
  /* The reference history for @P@_step, newest first. */
  for (i = @G@_HISTORY - 1; i > 0; --i) {
    s->xd_history[i] = s->xd_history[i - 1];
    s->xd_dot_history[i] = s->xd_dot_history[i - 1];
  }
  s->xd_history[0] = xd;
  s->xd_dot_history[0] = xd_dot;
  ++s->samples;
  return v;
}

double @P@_step(@P@_state *s, double y, double xd, double xd_dot, double xd_ddot) {
  const @P@_column *c = &@P@_columns[s->column];
  const double d = c->shift;
  double xd_fb = xd, xd_fb_dot = xd_dot;
  if (d > 0.0) {
    /* xd(t_k - d Ts) between the samples k - m and k - m + 1, m = ceil(d); history[j - 1]
       holds sample k - j. Before m samples: the first sample, extrapolated linearly. */
    const int m = (int)ceil(d);
    const double theta = (double)m - d; /* from the older sample, in (0, 1] or 0 */
    if (s->samples >= m) {
      const double p0 = s->xd_history[m - 1], d0 = s->xd_dot_history[m - 1] * c->ts;
      const double p1 = m == 1 ? xd : s->xd_history[m - 2];
      const double d1 = (m == 1 ? xd_dot : s->xd_dot_history[m - 2]) * c->ts;
      const double t2 = theta * theta, t3 = t2 * theta;
      if (theta == 0.0) {
        xd_fb = p0;
        xd_fb_dot = d0 / c->ts;
      } else {
        xd_fb = (2.0 * t3 - 3.0 * t2 + 1.0) * p0 + (t3 - 2.0 * t2 + theta) * d0 + (-2.0 * t3 + 3.0 * t2) * p1 +
                (t3 - t2) * d1;
        xd_fb_dot = ((6.0 * t2 - 6.0 * theta) * p0 + (3.0 * t2 - 4.0 * theta + 1.0) * d0 +
                     (-6.0 * t2 + 6.0 * theta) * p1 + (3.0 * t2 - 2.0 * theta) * d1) / c->ts;
      }
    } else {
      const double p0 = s->samples > 0 ? s->xd_history[s->samples - 1] : xd;
      const double r0 = s->samples > 0 ? s->xd_dot_history[s->samples - 1] : xd_dot;
      xd_fb = p0 - r0 * (d - (double)s->samples) * c->ts;
      xd_fb_dot = r0;
    }
  }
  return @P@_step_at(s, y, xd, xd_dot, xd_ddot, xd_fb, xd_fb_dot);
}
)";

}  // namespace piezotune::export_c_detail
