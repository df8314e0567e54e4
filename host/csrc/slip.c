// The slip controllers as plain C steps (slip.h). Each follows its paper section; the Python docstrings
// of slipgrip.control.{slip_avoidance,linear_slip,rotational_slip} state the equations.
#include "slip.h"

#include <math.h>

static const double TWO_PI = 6.283185307179586;

static int finite3(const double a[3]) { return isfinite(a[0]) && isfinite(a[1]) && isfinite(a[2]); }
static double max2(double a, double b) { return a > b ? a : b; }
static double min2(double a, double b) { return a < b ? a : b; }
static double clamp(double x, double lo, double hi) { return min2(max2(x, lo), hi); }

void sg_trapezoid_at(const sg_trapezoid_t *self, double t, double out[3])
{
    const double T = self->duration, d = self->distance, ta = self->ramp * T;
    const double vmax = d / (T * (1.0 - self->ramp)), acc = vmax / ta;
    if (t <= 0.0) {
        out[0] = out[1] = out[2] = 0.0;
    } else if (t >= T) {
        out[0] = d;
        out[1] = out[2] = 0.0;
    } else if (t < ta) {
        out[0] = 0.5 * acc * t * t;
        out[1] = acc * t;
        out[2] = acc;
    } else if (t <= T - ta) {
        out[0] = 0.5 * acc * ta * ta + vmax * (t - ta);
        out[1] = vmax;
        out[2] = 0.0;
    } else {
        const double r = T - t;
        out[0] = d - 0.5 * acc * r * r;
        out[1] = acc * r;
        out[2] = -acc;
    }
}

void sg_avoid_init(sg_avoid_t *self, const sg_avoid_config_t *cfg, sg_contact_t contact, double initial)
{
    self->cfg = *cfg;
    self->contact = contact;
    self->f_d = min2(isnan(initial) ? cfg->gamma_s * cfg->f_n_s_min : initial, cfg->max_force);
}

double sg_avoid_demand(const sg_avoid_t *self, const double f[3], const double v[3])
{
    const sg_avoid_config_t *k = &self->cfg;
    const double r = self->contact.r, mu = self->contact.mu_c;
    const double f_t = hypot(f[0], f[1]), tau = fabs(f[2]);
    const double norm = sqrt(f_t * f_t + (tau / r) * (tau / r));
    const double gamma_t = (f_t + k->eps) / (norm + k->eps);
    const double gamma_tau = (tau / r + k->eps) / (norm + k->eps);
    const double f_nt = f_t / (mu * gamma_t), f_ntau = tau / (mu * r * gamma_tau);
    const double slip = sqrt(v[0] * v[0] + v[1] * v[1] + (r * v[2]) * (r * v[2]));
    return k->gamma_s * max2(max2(f_nt, f_ntau), k->f_n_s_min) + k->k_p_s * slip;
}

double sg_avoid_step(sg_avoid_t *self, const double f[3], const double v[3])
{
    if (!finite3(f) || !finite3(v)) { return self->f_d; }
    const double f_nc = sg_avoid_demand(self, f, v), a = self->cfg.alpha_s;
    self->f_d = min2(f_nc > self->f_d ? f_nc : a * self->f_d + (1.0 - a) * f_nc, self->cfg.max_force);
    return self->f_d;
}

void sg_linear_slip_init(sg_linear_slip_t *self, const sg_linear_slip_config_t *cfg, sg_contact_t contact,
                         double distance, double duration, double f_start)
{
    self->cfg = *cfg;
    self->contact = contact;
    self->trajectory = (sg_trapezoid_t){distance, duration, 0.25};
    self->t = self->p = self->integral = self->v_prev = 0.0;
    self->f_s = f_start;
    self->still_since = -1.0;
    self->f_d = min2(max2(f_start, cfg->f_n_min), cfg->max_force);
    self->done = 0;
}

/// Gave up short of the target: after the trajectory time, standing still for settle_time while the law
/// asks for no more than its floor (it cannot lower the force any further to let the object go on). In
/// stick-slip the object stands still between bursts while the force is still coming down; giving up then
/// ends a slide short in a stick phase. t and still are this step's; *since keeps when the rest began (< 0:
/// moving or still above the floor).
static int gave_up(double *since, double t, int over_time, int still, double settle_time)
{
    if (over_time && still) {
        if (*since < 0.0) { *since = t; }
    } else {
        *since = -1.0;
    }
    return *since >= 0.0 && t - *since >= settle_time - 1e-9;
}

double sg_linear_slip_step(sg_linear_slip_t *self, const double f[3], const double v[3], double dt)
{
    if (!finite3(f) || !finite3(v) || !(dt > 0.0) || !isfinite(dt)) { return self->f_d; }
    const sg_linear_slip_config_t *k = &self->cfg;
    self->t += dt;
    const double v_t = hypot(v[0], v[1]);
    self->p += v_t * dt;
    double traj[3];
    sg_trapezoid_at(&self->trajectory, self->t, traj);
    const double v_c = traj[1] + k->k_p_v * (traj[0] - self->p);
    const double dv = (v_t - self->v_prev) / dt;
    self->v_prev = v_t;
    if (dv < 0.1) {
        self->f_s = k->alpha * self->f_s + (1.0 - k->alpha) * hypot(f[0], f[1]) / self->contact.mu_c;
    }
    const double e = v_c - v_t, bound = k->integral_limit / k->k_i_l;
    self->integral = clamp(self->integral + e * dt, -bound, bound);
    const double f_nc = self->f_s - k->k_p_l * self->f_s * e - k->k_i_l * self->integral + k->k_d_l * self->f_s * dv;
    const double distance = self->trajectory.distance;
    const int reached = self->p >= distance - k->tolerance;
    const int over_time = self->t >= self->trajectory.duration;
    const int up = gave_up(&self->still_since, self->t, over_time, v_t < k->still_speed && f_nc <= k->f_n_min,
                           k->settle_time);
    self->done = (uint8_t)(reached || (over_time && self->p > distance) || up);
    self->f_d = min2(max2(f_nc, k->f_n_min), k->max_force);
    return self->f_d;
}

void sg_rotational_slip_init(sg_rotational_slip_t *self, const sg_rotational_slip_config_t *cfg,
                             sg_contact_t contact, double angle, double duration, double f_start)
{
    self->cfg = *cfg;
    self->contact = contact;
    self->trajectory = (sg_trapezoid_t){angle, duration, 0.25};
    self->t = self->theta = self->turn = self->integral = self->w_prev = self->dw = self->w_f = 0.0;
    self->f_tau = f_start;
    self->f_t_hold = -1.0;
    self->still_since = -1.0;
    self->f_d = min2(f_start, cfg->max_force);
    self->done = 0;
}

double sg_rotational_slip_step(sg_rotational_slip_t *self, const double f[3], const double v[3], double dt)
{
    if (!finite3(f) || !finite3(v) || !(dt > 0.0) || !isfinite(dt)) { return self->f_d; }
    const sg_rotational_slip_config_t *k = &self->cfg;
    const sg_contact_t *c = &self->contact;
    self->t += dt;
    const double w_a = fabs(v[2]);
    // the net turn by default, not the paper's ∫|ω̄| dt: in stick-slip the object rocks back after each
    // burst, and counting that as turning stopped the case's rotations a degree short (29° counted, 28° turned)
    self->turn += v[2] * dt;
    self->theta = k->net_turn ? fabs(self->turn) : self->theta + w_a * dt;
    double traj[3];
    sg_trapezoid_at(&self->trajectory, self->t, traj);
    const double w_c = traj[1] + k->k_p_w * (traj[0] - self->theta);
    // the backward difference of a 120 Hz velocity with a few counts per window is mostly quantisation
    // noise, and k_D,τ f_τ turns it into swings of tens of N: it is low-passed, as is "still turning"
    const double dw_raw = (w_a - self->w_prev) / dt;
    self->w_prev = w_a;
    const double fc = k->derivative_cutoff_hz;
    const double beta = fc <= 0.0 ? 0.0 : exp(-TWO_PI * fc * dt);
    self->dw = beta * self->dw + (1.0 - beta) * dw_raw;
    self->w_f = beta * self->w_f + (1.0 - beta) * w_a;
    const double f_t = hypot(f[0], f[1]), tau = fabs(f[2]);
    if (self->f_t_hold < 0.0) { self->f_t_hold = f_t; }
    if (fabs(self->dw) < 0.1) {
        const double norm = sqrt(f_t * f_t + (tau / c->r) * (tau / c->r));
        const double gamma_tau = (tau / c->r + k->eps) / (norm + k->eps);
        self->f_tau = k->alpha * self->f_tau + (1.0 - k->alpha) * tau / (c->mu_c * c->r * gamma_tau);
    }
    const double e = w_c - w_a, bound = k->integral_limit / k->k_i_tau;
    self->integral = clamp(self->integral + e * dt, -bound, bound);
    const double f_nc = self->f_tau - k->k_p_tau * self->f_tau * e - k->k_i_tau * self->integral +
                        k->k_d_tau * self->f_tau * self->dw;
    // f̄_t collapses while the object stick-slips (it is falling, not loaded): the linear slip limit uses
    // the tangential load it was held against when the rotation started, if that is larger
    const double floor = max2(max2(f_t, self->f_t_hold) / c->mu_c, k->f_n_min);
    const double angle = self->trajectory.distance;
    const int over_time = self->t >= self->trajectory.duration;
    const int up = gave_up(&self->still_since, self->t, over_time, self->w_f < k->still_speed && f_nc <= floor,
                           k->settle_time);
    self->done = (uint8_t)(self->theta >= angle - k->tolerance || (over_time && self->theta > angle) || up);
    const double f_d = max2(f_nc, floor);
    self->f_d = min2(f_d > self->f_d ? f_d : k->decay * self->f_d + (1.0 - k->decay) * f_d, k->max_force);
    return self->f_d;
}

void sg_hinge_init(sg_hinge_t *self, const sg_hinge_config_t *cfg, sg_contact_t contact, double initial)
{
    self->cfg = *cfg;
    self->contact = contact;
    self->f_d = min2(initial, cfg->max_force);
}

double sg_hinge_step(sg_hinge_t *self, const double f[3], const double v[3])
{
    if (!finite3(f) || !finite3(v)) { return self->f_d; }
    const sg_hinge_config_t *k = &self->cfg;
    const double f_c = max2(k->gamma_h * hypot(f[0], f[1]) / self->contact.mu_c + k->k_p_h * hypot(v[0], v[1]),
                            k->f_n_min);
    // our grasp loop undershoots a large step down (the fingers let go and the object drops before the
    // force recovers), so decreases decay as in slip-avoidance
    self->f_d = min2(f_c > self->f_d ? f_c : k->alpha * self->f_d + (1.0 - k->alpha) * f_c, k->max_force);
    return self->f_d;
}

double sg_slip_law_f_d(const sg_slip_law_t *self)
{
    switch (self->kind) {
    case SG_SLIP_HOLD: return self->hold.f_d;
    case SG_SLIP_LINEAR: return self->linear.f_d;
    case SG_SLIP_ROTATE: return self->rotate.f_d;
    case SG_SLIP_HINGE: return self->hinge.f_d;
    default: return NAN;
    }
}
