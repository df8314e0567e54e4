/// The slip controllers (paper Secs. "Slip-Avoidance", "Linear Slip Control", "Rotational Slip Control",
/// "Hinge Mode") as plain C steps, and the law the host servo steps once per pair of velocity windows.
///
/// Each controller takes the mean wrench f̄ = (f_x, f_y, τ) in N, N, N·m and the mean slip v̄ = (v_x, v_y, ω)
/// in m/s, m/s, rad/s, both in the middle frame {M}, and returns the grasp force f_d in N, clamped to its
/// config's max_force. The slipgrip.control classes are thin wrappers of these (they check their inputs
/// and raise); here a non-finite input or a dt ≤ 0 leaves the state as it is and returns the last f_d, so
/// nothing non-finite ever reaches the servo. All in double: host-only, never in firmware.
///
/// The servo (servo.h) runs the active law in its own thread, as each window arrives, so a late Python
/// caller never delays a step (DESIGN.md "Real-time host runtime").
#ifndef SG_SLIP_H
#define SG_SLIP_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/// The contact estimate: Coulomb coefficient μ̄_c (> 0) and rim radius r̄ (m, > 0).
typedef struct sg_contact {
    double mu_c;
    double r;
} sg_contact_t;

/// Trapezoidal velocity profile: `distance` (m or rad) in `duration` s (> 0), accelerating for `ramp` of
/// the duration (0 < ramp ≤ 0.5) and decelerating as long.
typedef struct sg_trapezoid {
    double distance;
    double duration;
    double ramp;
} sg_trapezoid_t;

/// Position, velocity and acceleration at t s (clamped to the ends outside [0, duration]).
void sg_trapezoid_at(const sg_trapezoid_t *self, double t, double out[3]);

/// Slip-avoidance parameters (paper Tab. "Slip-aware control parameters"; ranges as SlipAvoidanceConfig).
typedef struct sg_avoid_config {
    double gamma_s;    ///< safety margin, > 0
    double k_p_s;      ///< N·s/m per m/s of slip, ≥ 0
    double f_n_s_min;  ///< N, lower limit of the holding force, ≥ 0
    double alpha_s;    ///< decay of decreases per step, [0, 1)
    double eps;        ///< N, keeps the load ratios finite at no load, > 0
    double max_force;  ///< N, > 0
} sg_avoid_config_t;

typedef struct sg_avoid {
    sg_avoid_config_t cfg;
    sg_contact_t contact;
    double f_d;        ///< N, the last output
} sg_avoid_t;

/// initial: N, clamped to max_force (NaN: γ_s·f_n,s,min).
void sg_avoid_init(sg_avoid_t *self, const sg_avoid_config_t *cfg, sg_contact_t contact, double initial);
/// f_n,c = γ_s max(f_n,t, f_n,τ, f_n,s,min) + k_P,s ‖S v̄‖ (N), no state.
double sg_avoid_demand(const sg_avoid_t *self, const double f[3], const double v[3]);
/// f_d: rises at once, decreases decay by α_s; ≤ max_force.
double sg_avoid_step(sg_avoid_t *self, const double f[3], const double v[3]);

/// Linear slip parameters (ranges as LinearSlipConfig).
typedef struct sg_linear_slip_config {
    double k_p_v, k_p_l, k_i_l, k_d_l, alpha, f_n_min, integral_limit, tolerance, still_speed, settle_time,
        max_force;
} sg_linear_slip_config_t;

typedef struct sg_linear_slip {
    sg_linear_slip_config_t cfg;
    sg_contact_t contact;
    sg_trapezoid_t trajectory;
    double t;            ///< s since the start (sum of the steps' dt)
    double p;            ///< m slid, ∫‖(v̄_x, v̄_y)‖ dt
    double f_s;          ///< N, the holding-force estimate
    double integral;     ///< m, ∫(v_c − v̄_t) dt (anti-windup bounded)
    double v_prev;       ///< m/s
    double still_since;  ///< s, when it came to rest after the trajectory time (< 0: moving)
    double f_d;          ///< N, the last output
    uint8_t done;
} sg_linear_slip_t;

void sg_linear_slip_init(sg_linear_slip_t *self, const sg_linear_slip_config_t *cfg, sg_contact_t contact,
                         double distance, double duration, double f_start);
double sg_linear_slip_step(sg_linear_slip_t *self, const double f[3], const double v[3], double dt);

/// Rotational slip parameters (ranges as RotationalSlipConfig).
typedef struct sg_rotational_slip_config {
    double k_p_w, k_p_tau, k_i_tau, k_d_tau, alpha, f_n_min, eps, integral_limit, tolerance, still_speed,
        settle_time, derivative_cutoff_hz, decay, max_force;
    uint8_t net_turn;  ///< 1: θ = |∫ω̄ dt|, the net turn; 0: the paper's θ = ∫|ω̄| dt (counts rocking as turning)
} sg_rotational_slip_config_t;

typedef struct sg_rotational_slip {
    sg_rotational_slip_config_t cfg;
    sg_contact_t contact;
    sg_trapezoid_t trajectory;
    double t;            ///< s since the start
    double turn;         ///< rad, ∫ω̄ dt (signed)
    double theta;        ///< rad turned: |∫ω̄ dt| (net_turn) or ∫|ω̄| dt
    double integral, w_prev, dw, w_f;
    double f_tau;        ///< N, the torque-holding force estimate
    double f_t_hold;     ///< N, the tangential load at the first step (< 0: not yet)
    double still_since;  ///< s (< 0: turning)
    double f_d;          ///< N, the last output
    uint8_t done;
} sg_rotational_slip_t;

void sg_rotational_slip_init(sg_rotational_slip_t *self, const sg_rotational_slip_config_t *cfg,
                             sg_contact_t contact, double angle, double duration, double f_start);
double sg_rotational_slip_step(sg_rotational_slip_t *self, const double f[3], const double v[3], double dt);

/// Hinge parameters (ranges as HingeConfig).
typedef struct sg_hinge_config {
    double gamma_h, k_p_h, f_n_min, alpha, max_force;
} sg_hinge_config_t;

typedef struct sg_hinge {
    sg_hinge_config_t cfg;
    sg_contact_t contact;
    double f_d;
} sg_hinge_t;

void sg_hinge_init(sg_hinge_t *self, const sg_hinge_config_t *cfg, sg_contact_t contact, double initial);
double sg_hinge_step(sg_hinge_t *self, const double f[3], const double v[3]);

/// Which law the servo steps.
enum sg_slip_kind {
    SG_SLIP_NONE = 0,    ///< none: f_d is what the caller set (sg_servo_set_target)
    SG_SLIP_HOLD = 1,    ///< slip-avoidance
    SG_SLIP_LINEAR = 2,  ///< linear slip, then slip-avoidance from its last f_d when done
    SG_SLIP_ROTATE = 3,  ///< rotational slip, then slip-avoidance from its last f_d when done
    SG_SLIP_HINGE = 4    ///< hinge mode
};

/// A slip law: which controller is active and the state of each (the servo steps it, servo.h).
typedef struct sg_slip_law {
    uint8_t kind;                   ///< sg_slip_kind
    sg_avoid_t hold;                ///< SG_SLIP_HOLD's state; its cfg is also that of a fallback hold
    sg_linear_slip_t linear;
    sg_rotational_slip_t rotate;
    sg_hinge_t hinge;
    double f_min;                   ///< N, a fallback holds at least this (SessionConfig.f_min)
} sg_slip_law_t;

/// Output of the active law (N), or NaN when kind is NONE.
double sg_slip_law_f_d(const sg_slip_law_t *self);

#ifdef __cplusplus
}
#endif

#endif
