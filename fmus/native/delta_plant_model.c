/* Lumped delta-robot dynamics: see delta_plant_model.h.
 *
 * Every expression mirrors components/plant.py term by term; Python evaluates
 * a + b + c as (a + b) + c, and so does C without contraction (-ffp-contract=off).
 * Python raises ZeroDivisionError on x / 0.0: those divisions are checked here
 * and reported as DP_SINGULAR.
 */
#include "delta_plant_model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

const char *const dp_split_names[DP_N_SPLITS] = {"paper", "uniform_rod"};

/* Sphere centres of ScalarModel._centres: S_i = B_i - r u_i, with sin and cos of theta_i. */
typedef struct {
    double x, y, z, s, c;
} centre;

static void centres(const dp_model *m, const double th[3], centre S[3]) {
    const double d = m->d, la = m->la;
    for (int i = 0; i < 3; i++) {
        const double s = sin(th[i]), c = cos(th[i]);
        const double rad = d + la * c;
        S[i].x = rad * m->ux[i];
        S[i].y = rad * m->uy[i];
        S[i].z = -la * s;
        S[i].s = s;
        S[i].c = c;
    }
}

/* ScalarModel._fk: trilateration of the three spheres of radius lb, lower solution. */
static int fk(const dp_model *m, const centre S[3], double p[3]) {
    const double x1 = S[0].x, y1 = S[0].y, z1 = S[0].z;
    const double x2 = S[1].x, y2 = S[1].y, z2 = S[1].z;
    const double x3 = S[2].x, y3 = S[2].y, z3 = S[2].z;
    const double ax = x2 - x1, ay = y2 - y1, az = z2 - z1;
    const double d = sqrt(ax * ax + ay * ay + az * az);
    if (d == 0.0) return DP_SINGULAR;
    const double ex0 = ax / d, ex1 = ay / d, ex2 = az / d;
    const double bx = x3 - x1, by = y3 - y1, bz = z3 - z1;
    const double i = ex0 * bx + ex1 * by + ex2 * bz;
    const double wx = bx - i * ex0, wy = by - i * ex1, wz = bz - i * ex2;
    const double j = sqrt(wx * wx + wy * wy + wz * wz);
    if (j == 0.0) return DP_SINGULAR;
    const double ey0 = wx / j, ey1 = wy / j, ey2 = wz / j;
    const double ez0 = ex1 * ey2 - ex2 * ey1, ez1 = ex2 * ey0 - ex0 * ey2, ez2 = ex0 * ey1 - ex1 * ey0;
    const double x = d / 2.0;
    const double y = (i * i + j * j) / (2.0 * j) - (i / j) * x;
    const double h2 = m->lb2 - x * x - y * y;
    if (!(h2 >= 0.0)) return DP_NO_ASSEMBLY;
    double h = sqrt(h2);
    if (ez2 > 0.0) h = -h;
    p[0] = x1 + x * ex0 + y * ey0 + h * ez0;
    p[1] = y1 + x * ex1 + y * ey1 + h * ez1;
    p[2] = z1 + x * ex2 + y * ey2 + h * ez2;
    return DP_MODEL_OK;
}

int dp_position(const dp_model *m, const double th[3], double p[3]) {
    centre S[3];
    centres(m, th, S);
    return fk(m, S, p);
}

/* ScalarModel._terms with p = None: (S, Jx, Jxdot w) of eqs. 8-12 as corrected. */
static int terms(const dp_model *m, const double th[3], const double w[3], centre S[3], double jx[3][3],
                 double jdw[3]) {
    const double la = m->la;
    double p[3];
    centres(m, th, S);
    const int st = fk(m, S, p);
    if (st != DP_MODEL_OK) return st;
    const double px = p[0], py = p[1], pz = p[2];
    const double sx0 = S[0].x, sy0 = S[0].y, sz0 = S[0].z, s0 = S[0].s, c0 = S[0].c;
    const double sx1 = S[1].x, sy1 = S[1].y, sz1 = S[1].z, s1 = S[1].s, c1 = S[1].c;
    const double sx2 = S[2].x, sy2 = S[2].y, sz2 = S[2].z, s2 = S[2].s, c2 = S[2].c;
    const double ux0 = m->ux[0], ux1 = m->ux[1], ux2 = m->ux[2];
    const double uy0 = m->uy[0], uy1 = m->uy[1], uy2 = m->uy[2];
    const double w0 = w[0], w1 = w[1], w2 = w[2];
    /* b_i = C_i - B_i = p - S_i; c_i = la (sin u_i, cos); bd_i = b_i . c_i */
    const double a = px - sx0, bb = py - sy0, c = pz - sz0;
    const double dd = px - sx1, e = py - sy1, f = pz - sz1;
    const double g = px - sx2, h = py - sy2, k = pz - sz2;
    const double cx0 = la * s0 * ux0, cy0 = la * s0 * uy0, cz0 = la * c0;
    const double cx1 = la * s1 * ux1, cy1 = la * s1 * uy1, cz1 = la * c1;
    const double cx2 = la * s2 * ux2, cy2 = la * s2 * uy2, cz2 = la * c2;
    const double bd0 = a * cx0 + bb * cy0 + c * cz0;
    const double bd1 = dd * cx1 + e * cy1 + f * cz1;
    const double bd2 = g * cx2 + h * cy2 + k * cz2;
    /* Qinv = adj(Q) / det */
    const double A = e * k - f * h, Bc = f * g - dd * k, C = dd * h - e * g;
    const double det = a * A + bb * Bc + c * C;
    if (det == 0.0) return DP_SINGULAR;
    const double inv = 1.0 / det;
    const double q00 = A * inv, q01 = (c * h - bb * k) * inv, q02 = (bb * f - c * e) * inv;
    const double q10 = Bc * inv, q11 = (a * k - c * g) * inv, q12 = (c * dd - a * f) * inv;
    const double q20 = C * inv, q21 = (bb * g - a * h) * inv, q22 = (a * e - bb * dd) * inv;
    /* Jx = -Qinv diag(bd) */
    const double j00 = -q00 * bd0, j01 = -q01 * bd1, j02 = -q02 * bd2;
    const double j10 = -q10 * bd0, j11 = -q11 * bd1, j12 = -q12 * bd2;
    const double j20 = -q20 * bd0, j21 = -q21 * bd1, j22 = -q22 * bd2;
    const double xd0 = j00 * w0 + j01 * w1 + j02 * w2;
    const double xd1 = j10 * w0 + j11 * w1 + j12 * w2;
    const double xd2 = j20 * w0 + j21 * w1 + j22 * w2;
    /* r_i = bdot_i . Xdot + Bdot_ii w_i, bdot_i = Xdot + c_i w_i, cdot_i = la w_i (cos u_i, -sin) */
    const double bx0 = xd0 + cx0 * w0, by0 = xd1 + cy0 * w0, bz0 = xd2 + cz0 * w0;
    const double bx1 = xd0 + cx1 * w1, by1 = xd1 + cy1 * w1, bz1 = xd2 + cz1 * w1;
    const double bx2 = xd0 + cx2 * w2, by2 = xd1 + cy2 * w2, bz2 = xd2 + cz2 * w2;
    const double l0 = la * w0, l1 = la * w1, l2 = la * w2;
    const double r0 = (bx0 * xd0 + by0 * xd1 + bz0 * xd2
                       + (bx0 * cx0 + by0 * cy0 + bz0 * cz0 + l0 * (c0 * (a * ux0 + bb * uy0) - c * s0)) * w0);
    const double r1 = (bx1 * xd0 + by1 * xd1 + bz1 * xd2
                       + (bx1 * cx1 + by1 * cy1 + bz1 * cz1 + l1 * (c1 * (dd * ux1 + e * uy1) - f * s1)) * w1);
    const double r2 = (bx2 * xd0 + by2 * xd1 + bz2 * xd2
                       + (bx2 * cx2 + by2 * cy2 + bz2 * cz2 + l2 * (c2 * (g * ux2 + h * uy2) - k * s2)) * w2);
    jdw[0] = -(q00 * r0 + q01 * r1 + q02 * r2);
    jdw[1] = -(q10 * r0 + q11 * r1 + q12 * r2);
    jdw[2] = -(q20 * r0 + q21 * r1 + q22 * r2);
    jx[0][0] = j00; jx[0][1] = j01; jx[0][2] = j02;
    jx[1][0] = j10; jx[1][1] = j11; jx[1][2] = j12;
    jx[2][0] = j20; jx[2][1] = j21; jx[2][2] = j22;
    return DP_MODEL_OK;
}

/* _solve3: m x = r by Cramer's rule. */
static int solve3(const double m[3][3], const double r[3], double x[3]) {
    const double a = m[0][0], b = m[0][1], c = m[0][2];
    const double d = m[1][0], e = m[1][1], f = m[1][2];
    const double g = m[2][0], h = m[2][1], k = m[2][2];
    const double A = e * k - f * h, B = f * g - d * k, C = d * h - e * g;
    const double det = a * A + b * B + c * C;
    if (det == 0.0) return DP_SINGULAR;
    x[0] = (r[0] * A + r[1] * (c * h - b * k) + r[2] * (b * f - c * e)) / det;
    x[1] = (r[0] * B + r[1] * (a * k - c * g) + r[2] * (c * d - a * f)) / det;
    x[2] = (r[0] * C + r[1] * (b * g - a * h) + r[2] * (a * e - b * d)) / det;
    return DP_MODEL_OK;
}

int dp_acceleration(const dp_model *m, const double th[3], const double w[3], const double tau[3],
                    double acc[3]) {
    const double meq = m->meq, ieq = m->ieq;
    centre S[3];
    double jx[3][3], bias[3];
    const int st = terms(m, th, w, S, jx, bias);
    if (st != DP_MODEL_OK) return st;
    const double j00 = jx[0][0], j01 = jx[0][1], j02 = jx[0][2];
    const double j10 = jx[1][0], j11 = jx[1][1], j12 = jx[1][2];
    const double j20 = jx[2][0], j21 = jx[2][1], j22 = jx[2][2];
    const double b0 = bias[0], b1 = bias[1], b2 = bias[2] + m->g;
    const double k = m->k;
    double r[3], t[3] = {tau[0], tau[1], tau[2]};
    if (m->friction) /* JointFriction.torque, then friction_rk4's stage: tau - f */
        for (int i = 0; i < 3; i++) t[i] = tau[i] - (m->fb[i] * w[i] + m->fc[i] * tanh(w[i] / m->fs));
    r[0] = t[0] + k * S[0].c - meq * (j00 * b0 + j10 * b1 + j20 * b2);
    r[1] = t[1] + k * S[1].c - meq * (j01 * b0 + j11 * b1 + j21 * b2);
    r[2] = t[2] + k * S[2].c - meq * (j02 * b0 + j12 * b1 + j22 * b2);
    const double m00 = ieq + meq * (j00 * j00 + j10 * j10 + j20 * j20);
    const double m11 = ieq + meq * (j01 * j01 + j11 * j11 + j21 * j21);
    const double m22 = ieq + meq * (j02 * j02 + j12 * j12 + j22 * j22);
    const double m01 = meq * (j00 * j01 + j10 * j11 + j20 * j21);
    const double m02 = meq * (j00 * j02 + j10 * j12 + j20 * j22);
    const double m12 = meq * (j01 * j02 + j11 * j12 + j21 * j22);
    const double M[3][3] = {{m00, m01, m02}, {m01, m11, m12}, {m02, m12, m22}};
    return solve3(M, r, acc);
}

int dp_rk4_step(const dp_model *m, double th[3], double w[3], const double tau[3], double h, int substeps) {
    double t0 = th[0], t1 = th[1], t2 = th[2];
    double w0 = w[0], w1 = w[1], w2 = w[2];
    const double dt = h / substeps;
    const double half = 0.5 * dt, sixth = dt / 6.0;
    int st;
    for (int n = 0; n < substeps; n++) {
        double a1[3], a2[3], a3[3], a4[3], v2[3], v3[3], v4[3], q[3], v[3];
        v[0] = w0; v[1] = w1; v[2] = w2;
        q[0] = t0; q[1] = t1; q[2] = t2;
        if ((st = dp_acceleration(m, q, v, tau, a1)) != DP_MODEL_OK) return st;
        v2[0] = w0 + half * a1[0]; v2[1] = w1 + half * a1[1]; v2[2] = w2 + half * a1[2];
        q[0] = t0 + half * w0; q[1] = t1 + half * w1; q[2] = t2 + half * w2;
        if ((st = dp_acceleration(m, q, v2, tau, a2)) != DP_MODEL_OK) return st;
        v3[0] = w0 + half * a2[0]; v3[1] = w1 + half * a2[1]; v3[2] = w2 + half * a2[2];
        q[0] = t0 + half * v2[0]; q[1] = t1 + half * v2[1]; q[2] = t2 + half * v2[2];
        if ((st = dp_acceleration(m, q, v3, tau, a3)) != DP_MODEL_OK) return st;
        v4[0] = w0 + dt * a3[0]; v4[1] = w1 + dt * a3[1]; v4[2] = w2 + dt * a3[2];
        q[0] = t0 + dt * v3[0]; q[1] = t1 + dt * v3[1]; q[2] = t2 + dt * v3[2];
        if ((st = dp_acceleration(m, q, v4, tau, a4)) != DP_MODEL_OK) return st;
        t0 = t0 + sixth * (w0 + 2.0 * (v2[0] + v3[0]) + v4[0]);
        t1 = t1 + sixth * (w1 + 2.0 * (v2[1] + v3[1]) + v4[1]);
        t2 = t2 + sixth * (w2 + 2.0 * (v2[2] + v3[2]) + v4[2]);
        w0 = w0 + sixth * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0]);
        w1 = w1 + sixth * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1]);
        w2 = w2 + sixth * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2]);
    }
    /* Python would carry an infinite or NaN state on and fail one step later; stop here. */
    if (!(isfinite(t0) && isfinite(t1) && isfinite(t2) && isfinite(w0) && isfinite(w1) && isfinite(w2)))
        return DP_SINGULAR;
    th[0] = t0; th[1] = t1; th[2] = t2;
    w[0] = w0; w[1] = w1; w[2] = w2;
    return DP_MODEL_OK;
}

void dp_model_init(dp_model *m, const dp_params *p) {
    m->d = p->R - p->r;
    m->la = p->la;
    m->lb2 = pow(p->lb, 2.0); /* Python's float ** 2 is C pow() */
    /* components.kinematics.U: alpha_i = 2 (i-1) pi / 3, numpy's 2.0 * np.pi / 3.0 and 4.0 * np.pi / 3.0 */
    const double alpha[3] = {0.0, 2.0 * M_PI / 3.0, 4.0 * M_PI / 3.0};
    for (int i = 0; i < 3; i++) {
        m->ux[i] = cos(alpha[i]);
        m->uy[i] = sin(alpha[i]);
    }
    /* RobotParameters.elbow_passive_mass, .I_eq, .m_eq, .arm_mass_moment (times g) */
    const int paper = strcmp(p->passive_link_split, "paper") == 0;
    const double elbow = paper ? 2.0 * p->m_l / 3.0 : p->m_l / 2.0;
    m->ieq = p->I_m + (p->m_b / 3.0 + elbow + p->m_c) * pow(p->la, 2.0);
    m->meq = paper ? p->m_p + p->m_l + p->payload : p->m_p + 1.5 * p->m_l + p->payload;
    m->g = p->g;
    m->k = (p->m_b / 2.0 + elbow + p->m_c) * p->la * p->g;
    m->friction = 0;
    for (int i = 0; i < 3; i++) m->fb[i] = m->fc[i] = 0.0;
    m->fs = 0.01;
}

int dp_model_friction(dp_model *m, const double b[3], const double c[3], double s, char *msg, size_t n) {
    const char *names[2] = {"viscous", "coulomb"};
    const double *values[2] = {b, c};
    for (int k = 0; k < 2; k++)
        for (int i = 0; i < 3; i++)
            if (!isfinite(values[k][i]) || values[k][i] < 0.0) {
                char v[40];
                dp_repr(values[k][i], v, sizeof v);
                snprintf(msg, n, "friction_%s[%d] = %s must be a finite number >= 0", names[k], i + 1, v);
                return 1;
            }
    if (!isfinite(s) || !(s > 0.0)) {
        char v[40];
        dp_repr(s, v, sizeof v);
        snprintf(msg, n, "friction_smoothing = %s rad/s must be a finite number > 0 (tanh(omega / 0) is not a "
                 "number)", v);
        return 1;
    }
    m->friction = 0;
    for (int i = 0; i < 3; i++) {
        m->fb[i] = b[i];
        m->fc[i] = c[i];
        if (b[i] != 0.0 || c[i] != 0.0) m->friction = 1;
    }
    m->fs = s;
    return 0;
}

int dp_stable_substeps(const dp_model *m, double h, int substeps, char *msg, size_t n) {
    if (!m->friction) return substeps;
    double slope = 0.0;
    for (int i = 0; i < 3; i++) {
        const double si = m->fb[i] + m->fc[i] / m->fs;
        if (i == 0 || si > slope) slope = si;
    }
    const double needed = h * slope / m->ieq / 2.0;
    if (!(needed <= DP_MAX_SUBSTEPS)) {
        snprintf(msg, n, "friction_viscous + friction_coulomb / friction_smoothing = %.6g N*m*s/rad at rest is "
                 "too stiff for a step of %.6g s: it would take %.3g RK4 steps, more than %d", slope, h, needed,
                 DP_MAX_SUBSTEPS);
        return -1;
    }
    return ceil(needed) > substeps ? (int)ceil(needed) : substeps;
}

void dp_repr(double v, char *buf, size_t n) {
    if (isnan(v)) { snprintf(buf, n, "nan"); return; }
    if (isinf(v)) { snprintf(buf, n, v > 0 ? "inf" : "-inf"); return; }
    /* shortest number of significant digits that reads back as v */
    char digits[40];
    int prec = 1;
    for (; prec < 17; prec++) {
        snprintf(digits, sizeof digits, "%.*e", prec - 1, v);
        if (strtod(digits, NULL) == v) break;
    }
    snprintf(digits, sizeof digits, "%.*e", prec - 1, v);
    /* digits = [-]d[.ddd]e[+-]XX: Python's repr is fixed-point for -4 <= exponent < 16 */
    char *e = strchr(digits, 'e');
    const int exponent = atoi(e + 1);
    *e = '\0';
    if (exponent < -4 || exponent >= 16) {
        snprintf(buf, n, "%se%c%02d", digits, exponent < 0 ? '-' : '+', abs(exponent));
        return;
    }
    const int decimals = prec - 1 - exponent;
    snprintf(buf, n, "%.*f", decimals > 0 ? decimals : 1, v);
}

/* Append text to buf (capacity n, used *j) if it fits whole; 0 when it did not fit. */
static int append(char *buf, size_t n, size_t *j, const char *text) {
    const size_t l = strlen(text);
    if (*j + l >= n) return 0;
    memcpy(buf + *j, text, l + 1);
    *j += l;
    return 1;
}

void dp_repr_string(const char *v, char *buf, size_t n) {
    if (n == 0) return;
    buf[0] = '\0';
    /* Python quotes with ' unless the text has a ' and no " */
    const char quote = strchr(v, '\'') && !strchr(v, '"') ? '"' : '\'';
    const char q[2] = {quote, '\0'};
    size_t j = 0;
    if (!append(buf, n, &j, q)) return;
    for (const unsigned char *c = (const unsigned char *)v; *c; c++) {
        char one[8];
        if (*c == '\\') snprintf(one, sizeof one, "\\\\");
        else if (*c == (unsigned char)quote) snprintf(one, sizeof one, "\\%c", quote);
        else if (*c == '\t') snprintf(one, sizeof one, "\\t");
        else if (*c == '\n') snprintf(one, sizeof one, "\\n");
        else if (*c == '\r') snprintf(one, sizeof one, "\\r");
        else if (*c < 0x20 || *c == 0x7f) snprintf(one, sizeof one, "\\x%02x", *c);
        else snprintf(one, sizeof one, "%c", *c);
        if (!append(buf, n, &j, one)) return;
    }
    append(buf, n, &j, q);
}

int dp_check_params(const dp_params *p, char *msg, size_t n) {
    int known = 0;
    for (int i = 0; i < DP_N_SPLITS; i++) known |= strcmp(p->passive_link_split, dp_split_names[i]) == 0;
    if (!known) {
        char v[1024], list[256];
        size_t j = 0;
        dp_repr_string(p->passive_link_split, v, sizeof v);
        append(list, sizeof list, &j, "[");
        for (int i = 0; i < DP_N_SPLITS; i++) {
            char name[64];
            dp_repr_string(dp_split_names[i], name, sizeof name);
            if (i) append(list, sizeof list, &j, ", ");
            append(list, sizeof list, &j, name);
        }
        append(list, sizeof list, &j, "]");
        snprintf(msg, n, "robot parameter passive_link_split=%s must be one of %s", v, list);
        return 1;
    }
    const char *names[11] = {"la", "lb", "R", "r", "m_p", "m_b", "m_l", "I_m", "m_c", "payload", "g"};
    const double values[11] = {p->la, p->lb, p->R, p->r, p->m_p, p->m_b, p->m_l, p->I_m, p->m_c, p->payload, p->g};
    char a[40], b[40];
    for (int i = 0; i < 11; i++) {
        if (!isfinite(values[i])) {
            dp_repr(values[i], a, sizeof a);
            snprintf(msg, n, "robot parameter %s=%s must be finite", names[i], a);
            return 1;
        }
    }
    for (int i = 0; i < 8; i++) { /* la .. I_m */
        if (values[i] <= 0.0) {
            dp_repr(values[i], a, sizeof a);
            snprintf(msg, n, "robot parameter %s=%s must be > 0", names[i], a);
            return 1;
        }
    }
    for (int i = 8; i < 11; i++) { /* m_c, payload, g */
        if (values[i] < 0.0) {
            dp_repr(values[i], a, sizeof a);
            snprintf(msg, n, "robot parameter %s=%s must be >= 0", names[i], a);
            return 1;
        }
    }
    /* a chain closes for some pose on the axis iff |R - r| < la + lb */
    if (fabs(p->R - p->r) >= p->la + p->lb) {
        dp_repr(fabs(p->R - p->r), a, sizeof a);
        dp_repr(p->la + p->lb, b, sizeof b);
        snprintf(msg, n, "geometry cannot be assembled: |R - r| = %s m >= la + lb = %s m", a, b);
        return 1;
    }
    return 0;
}
