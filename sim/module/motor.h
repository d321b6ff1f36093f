/* What the compiled substep loops share (sim/physics/planar/_substeps.c,
 * sim/physics/mujoco/_substeps.c): the
 * motor side of the SEA modules, SeaMotors.drive and SeaMotors.backdrive (sim/module/motor.py) for
 * one module, with numpy's operations in numpy's order so that compiled and numpy loops give
 * the same bits, and the checks of the buffers they are handed. Include after Python.h;
 * compile without floating-point contraction (setup.py). */

#ifndef SEA_SUBSTEPS_H
#define SEA_SUBSTEPS_H

/* numpy's maximum and minimum: NaN in either gives NaN. */
static inline double np_max(double a, double b) { return (a >= b || a != a) ? a : b; }
static inline double np_min(double a, double b) { return (a <= b || a != a) ? a : b; }

typedef struct {
    double *theta_m;          /* motor angles, updated */
    unsigned char *sat;       /* the torque limit was met this period, or-ed */
    const double *target, *velocity_ff, *speed_limit, *reach; /* reach: torque_limit / k */
    const unsigned char *limp;
    int any_limp;
    double servo_rate;
} sea_motors;

/* One servo substep of h seconds against output angle theta_o (SeaMotors.drive). */
static inline void sea_drive(sea_motors *m, long i, double theta_o, double h)
{
    double vmax = m->speed_limit[i];
    double rate = np_min(np_max(m->velocity_ff[i] + m->servo_rate * (m->target[i] - m->theta_m[i]),
                                -vmax), vmax);
    double free_ = m->theta_m[i] + rate * h;
    double held = np_min(np_max(free_, theta_o - m->reach[i]), theta_o + m->reach[i]);
    m->sat[i] |= held != free_;
    m->theta_m[i] = (m->any_limp && m->limp[i]) ? theta_o : held;
}

/* After the output moved (SeaMotors.backdrive). */
static inline void sea_backdrive(sea_motors *m, long i, double theta_o)
{
    double held = np_min(np_max(m->theta_m[i], theta_o - m->reach[i]), theta_o + m->reach[i]);
    m->sat[i] |= held != m->theta_m[i];
    m->theta_m[i] = (m->any_limp && m->limp[i]) ? theta_o : held;
}

/* A buffer of `bytes` bytes, or 0 with a ValueError. */
static inline int need(Py_buffer *b, Py_ssize_t bytes, const char *name)
{
    if (b->len != bytes) {
        PyErr_Format(PyExc_ValueError, "%s: %zd bytes, expected %zd", name, b->len, bytes);
        return 0;
    }
    return 1;
}

/* The motors of n modules on SeaMotors' arrays (theta_m, _sat, target, velocity_ff,
 * speed_limit, _reach, _limp), or 0 with a ValueError when one has the wrong size. */
static inline int sea_motors_on(sea_motors *m, Py_ssize_t n, Py_buffer *theta_m, Py_buffer *sat,
                         Py_buffer *target, Py_buffer *vff, Py_buffer *vmax, Py_buffer *reach,
                         Py_buffer *limp, int any_limp, double servo_rate)
{
    Py_ssize_t nb = n * (Py_ssize_t)sizeof(double);
    if (!(need(theta_m, nb, "theta_m") && need(sat, n, "sat") && need(target, nb, "target")
          && need(vff, nb, "velocity_ff") && need(vmax, nb, "speed_limit")
          && need(reach, nb, "reach") && need(limp, n, "limp")))
        return 0;
    *m = (sea_motors){(double *)theta_m->buf, (unsigned char *)sat->buf,
                      (const double *)target->buf, (const double *)vff->buf,
                      (const double *)vmax->buf, (const double *)reach->buf,
                      (const unsigned char *)limp->buf, any_limp, servo_rate};
    return 1;
}

#endif
