/* Lumped delta-robot dynamics (paper eqs. 8-22 as in docs/paper-notes.md) in C.
 *
 * A transcription of components/plant.py (ScalarModel.acceleration, .position,
 * ._fk, ._terms, _solve3 and .rk4_step): the same floating-point operations in
 * the same order, so that compiled with -O2 -ffp-contract=off (no -ffast-math)
 * the results equal the Python ones to rounding (the tests compare to 1e-12).
 *
 * All quantities in SI units: lengths m, masses kg, inertia kg*m^2, angles rad,
 * rates rad/s, torques N*m, gravity m/s^2 along -Z. Frames: base frame at the
 * centre of the fixed triangle, Z up, platform below the base (z < 0); theta_i
 * positive when arm i swings down.
 */
#ifndef DELTA_PLANT_MODEL_H
#define DELTA_PLANT_MODEL_H

#include <stddef.h>

/* Robot parameters (paper Table 1), the fields of components.parameters.RobotParameters. */
typedef struct {
    double la;      /* active (upper) arm length, m */
    double lb;      /* passive (lower) link length, m */
    double R;       /* fixed-platform radius, m */
    double r;       /* moving-platform radius, m */
    double m_p;     /* moving-platform mass, kg */
    double m_b;     /* active-arm mass, kg */
    double m_l;     /* passive-link mass (one link), kg */
    double I_m;     /* motor rotor inertia, kg*m^2 */
    double m_c;     /* spherical-joint mass at the elbow, kg */
    double payload; /* payload carried by the platform, kg */
    double g;       /* gravitational acceleration along -Z, m/s^2 */
    const char *passive_link_split; /* lumping of m_l: "paper" (2/3 at the elbow) or "uniform_rod" (1/2) */
} dp_params;

/* The valid values of passive_link_split, in the order of components.parameters.PASSIVE_LINK_SPLITS. */
#define DP_N_SPLITS 2
extern const char *const dp_split_names[DP_N_SPLITS];

/* Constants of ScalarModel.__init__. */
typedef struct {
    double d;       /* R - r, m */
    double la;      /* m */
    double lb2;     /* lb^2, m^2 */
    double ux[3];   /* u_i = (cos alpha_i, sin alpha_i, 0), alpha_i = 2 (i-1) pi / 3 */
    double uy[3];
    /* m_elbow = 2 m_l/3 ("paper") or m_l/2 ("uniform_rod"): RobotParameters.elbow_passive_mass */
    double ieq;     /* I_eq = I_m + (m_b/3 + m_elbow + m_c) la^2, kg*m^2 (eq. 22) */
    double meq;     /* m_eq = m_p + m_l + payload ("paper", eqs. 21-22) or m_p + 1.5 m_l + payload, kg */
    double g;       /* m/s^2 */
    double k;       /* arm_mass_moment g = (m_b/2 + m_elbow + m_c) la g, N*m */
    /* joint friction (components.friction): tau_f,i = fb_i w_i + fc_i tanh(w_i / fs), taken off tau */
    int friction;   /* 0: none (every coefficient 0), the frictionless arithmetic itself */
    double fb[3];   /* viscous, N*m*s/rad */
    double fc[3];   /* Coulomb, N*m */
    double fs;      /* the Coulomb term's smoothing, rad/s (> 0) */
} dp_model;

/* Results of the model functions. */
enum {
    DP_MODEL_OK = 0,
    DP_NO_ASSEMBLY = 1, /* forward kinematics: the three chains do not close */
    DP_SINGULAR = 2     /* a division by exactly zero, or a non-finite result */
};

/* 0 if p is valid, else 1 and a message as RobotParameters.__post_init__ raises (in its order:
 * passive_link_split first, then the numbers). */
int dp_check_params(const dp_params *p, char *msg, size_t n);

/* The constants of ScalarModel.__init__; p must have passed dp_check_params. */
void dp_model_init(dp_model *m, const dp_params *p);

/* Joint friction of the model (dp_model_init leaves none): b (N*m*s/rad) and c (N*m) per joint, >= 0, and
 * the smoothing s (rad/s) > 0; 0 if they are valid, else 1 and a message as JointFriction raises. */
int dp_model_friction(dp_model *m, const double b[3], const double c[3], double s, char *msg, size_t n);

/* RK4 steps for a step of h seconds: substeps, or more where friction's slope at rest over I_eq would take
 * |h lambda| past 2 (components.friction.stable_substeps); -1 (and a message) where that is more than
 * DP_MAX_SUBSTEPS. */
#define DP_MAX_SUBSTEPS 1000
int dp_stable_substeps(const dp_model *m, double h, int substeps, char *msg, size_t n);

/* Platform position p (m) for theta (rad): lower intersection of the three spheres. */
int dp_position(const dp_model *m, const double th[3], double p[3]);

/* thetaddot (rad/s^2) for theta (rad), omega (rad/s), tau (N*m):
 * M thetaddot = tau - G_arm - m_eq Jx^T (Jxdot omega - g_vec). */
int dp_acceleration(const dp_model *m, const double th[3], const double w[3], const double tau[3],
                    double acc[3]);

/* Advance (th, w) in place by h seconds under constant tau with `substeps` classical RK4
 * steps. On failure th and w are left unchanged. */
int dp_rk4_step(const dp_model *m, double th[3], double w[3], const double tau[3], double h, int substeps);

/* A double formatted as Python's repr() does (shortest round-trip digits). */
void dp_repr(double v, char *buf, size_t n);

/* A string quoted as Python's repr() of a str does (bytes >= 0x80 are copied as they are). */
void dp_repr_string(const char *v, char *buf, size_t n);

#endif
