/* The motor model's per-period arithmetic in compiled code (sim/module/motor.py, SeaMotors): what
 * every
 * backend does with the motors at the end of each control period and at each SYNC, over all
 * modules in one call instead of some fifteen numpy calls on arrays of 18 each.
 *
 * - end: SeaMotors.end, the motor speed over the period, the saturation flags and the winding's
 *   heat (temperature updated in place, as `+=` does);
 * - sensors: SeaMotors.sensors, what the module's electronics read (the caller hands the
 *   output arrays, one fresh set per call, as numpy's copies are);
 * - ideal_period: the substeps of IdealBackend.step (sim/physics/backend.py) for joints none of
 * which
 *   is limp: the servo substep (SeaMotors.drive), the output's exact zero-order-hold step, the
 *   back-drive (SeaMotors.backdrive), as sim/module/motor.h has them for the other engines.
 *
 * Each does numpy's operations in numpy's order, so both paths give the same bits
 * (tests/test_motor_kernel.py): x ** 2 is numpy's square (x * x), and the supply's sag sums
 * |current| the way numpy's add.reduce does (pairwise_sum). Compile without floating-point
 * contraction (setup.py). Arrays are float64 (bool for the flags), C-contiguous, of one length;
 * their sizes are checked here. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>

#include "motor.h" /* need, the servo substep and the back-drive */

#define PW_BLOCKSIZE 128 /* numpy's pairwise summation: its block and its eight accumulators */

static double pairwise_sum(const double *a, Py_ssize_t n)
{
    if (n < 8) {
        double res = 0.;
        for (Py_ssize_t i = 0; i < n; i++)
            res += a[i];
        return res;
    }
    if (n <= PW_BLOCKSIZE) {
        double r[8], res;
        Py_ssize_t i;
        for (int j = 0; j < 8; j++)
            r[j] = a[j];
        for (i = 8; i < n - (n % 8); i += 8)
            for (int j = 0; j < 8; j++)
                r[j] += a[i + j];
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++)
            res += a[i];
        return res;
    }
    Py_ssize_t n2 = n / 2;
    n2 -= n2 % 8;
    return pairwise_sum(a, n2) + pairwise_sum(a + n2, n - n2);
}

static void release(Py_buffer *b[], int k)
{
    for (int i = 0; i < k; i++)
        PyBuffer_Release(b[i]);
}

/* end(theta_m, start, theta_o, k, sat, limp, temperature, omega_m_out, saturated_out,
 *     dt, kt, r_winding, r_thermal, ambient, tau_thermal) */
static PyObject *end(PyObject *self, PyObject *args)
{
    Py_buffer tm, st, to, k, sat, limp, temp, om, so;
    double dt, kt, rw, rth, amb, tau;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*w*w*w*dddddd", &tm, &st, &to, &k, &sat, &limp,
                          &temp, &om, &so, &dt, &kt, &rw, &rth, &amb, &tau))
        return NULL;
    Py_buffer *all[] = {&tm, &st, &to, &k, &sat, &limp, &temp, &om, &so};
    Py_ssize_t n = tm.len / (Py_ssize_t)sizeof(double), nb = n * (Py_ssize_t)sizeof(double);
    PyObject *result = NULL;
    if (need(&st, nb, "start") && need(&to, nb, "theta_o") && need(&k, nb, "k")
            && need(&sat, n, "sat") && need(&limp, n, "limp") && need(&temp, nb, "temperature")
            && need(&om, nb, "omega_m") && need(&so, n, "saturated")) {
        const double *m = tm.buf, *s = st.buf, *o = to.buf, *kk = k.buf;
        const uint8_t *sa = sat.buf, *li = limp.buf;
        double *t = temp.buf, *w = om.buf;
        uint8_t *out = so.buf;
        for (Py_ssize_t i = 0; i < n; i++) {
            w[i] = (m[i] - s[i]) / dt;
            out[i] = sa[i] && !li[i];
            double x = (kk[i] * (m[i] - o[i])) / kt;
            double loss = (x * x) * rw;
            t[i] += (dt * (loss * rth - (t[i] - amb))) / tau;
        }
        result = Py_NewRef(Py_None);
    }
    release(all, 9);
    return result;
}

/* sensors(theta_o, omega_o, theta_m, omega_m, saturated, temperature, k, kt, ambient, supply,
 *         output_angle, motor_angle, output_velocity, motor_velocity, torque_saturated,
 *         motor_temperature, board_temperature, current, voltage) */
static PyObject *sensors(PyObject *self, PyObject *args)
{
    Py_buffer to, wo, tm, wm, sat, temp, k, oa, ma, ov, mv, ts, mt, bt, cur, volt;
    double kt, amb, supply;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*dddw*w*w*w*w*w*w*w*w*", &to, &wo, &tm, &wm,
                          &sat, &temp, &k, &kt, &amb, &supply, &oa, &ma, &ov, &mv, &ts, &mt,
                          &bt, &cur, &volt))
        return NULL;
    Py_buffer *all[] = {&to, &wo, &tm, &wm, &sat, &temp, &k, &oa, &ma, &ov, &mv, &ts, &mt, &bt,
                        &cur, &volt};
    Py_ssize_t n = to.len / (Py_ssize_t)sizeof(double), nb = n * (Py_ssize_t)sizeof(double);
    PyObject *result = NULL;
    if (need(&wo, nb, "omega_o") && need(&tm, nb, "theta_m") && need(&wm, nb, "omega_m")
            && need(&sat, n, "saturated") && need(&temp, nb, "temperature") && need(&k, nb, "k")
            && need(&oa, nb, "output_angle") && need(&ma, nb, "motor_angle")
            && need(&ov, nb, "output_velocity") && need(&mv, nb, "motor_velocity")
            && need(&ts, n, "torque_saturated") && need(&mt, nb, "motor_temperature")
            && need(&bt, nb, "board_temperature") && need(&cur, nb, "current")
            && need(&volt, nb, "voltage")) {
        const double *o = to.buf, *wout = wo.buf, *m = tm.buf, *wmot = wm.buf, *t = temp.buf,
                     *kk = k.buf;
        const uint8_t *s = sat.buf;
        double *c = cur.buf, *v = volt.buf, *board = bt.buf;
        uint8_t *tsat = ts.buf;
        for (Py_ssize_t i = 0; i < n; i++) {
            ((double *)oa.buf)[i] = o[i];
            ((double *)ma.buf)[i] = m[i];
            ((double *)ov.buf)[i] = wout[i];
            ((double *)mv.buf)[i] = wmot[i];
            tsat[i] = s[i];
            ((double *)mt.buf)[i] = t[i];
            board[i] = amb + 0.3 * (t[i] - amb);
            c[i] = (kk[i] * (m[i] - o[i])) / kt;
            v[i] = fabs(c[i]); /* |current|, summed below (then the voltage itself) */
        }
        double sag = supply - 0.05 * pairwise_sum(v, n);
        for (Py_ssize_t i = 0; i < n; i++)
            v[i] = sag;
        result = Py_NewRef(Py_None);
    }
    release(all, 16);
    return result;
}

/* ideal_period(theta_o, omega_o, p00, p01, p10, p11, g0, g1, load, theta_m, sat, target,
 *              velocity_ff, speed_limit, reach, limp, servo_rate, steps, h)
 * `steps` substeps of h seconds; theta_o, omega_o, theta_m and sat updated in place. Each
 * joint on its own (they do not interact), so joint by joint rather than substep by substep:
 * the same operations on the same values as numpy's loop. */
static PyObject *ideal_period(PyObject *self, PyObject *args)
{
    Py_buffer to, wo, c00, c01, c10, c11, cg0, cg1, ld, tm, sat, tg, vff, vmax, reach, limp;
    double servo_rate, h;
    int steps;
    if (!PyArg_ParseTuple(args, "w*w*y*y*y*y*y*y*y*w*w*y*y*y*y*y*did", &to, &wo, &c00, &c01,
                          &c10, &c11, &cg0, &cg1, &ld, &tm, &sat, &tg, &vff, &vmax, &reach,
                          &limp, &servo_rate, &steps, &h))
        return NULL;
    Py_buffer *all[] = {&to, &wo, &c00, &c01, &c10, &c11, &cg0, &cg1, &ld, &tm, &sat, &tg, &vff,
                        &vmax, &reach, &limp};
    Py_ssize_t n = to.len / (Py_ssize_t)sizeof(double), nb = n * (Py_ssize_t)sizeof(double);
    PyObject *result = NULL;
    sea_motors m;
    if (need(&wo, nb, "omega_o") && need(&c00, nb, "p00") && need(&c01, nb, "p01")
            && need(&c10, nb, "p10") && need(&c11, nb, "p11") && need(&cg0, nb, "g0")
            && need(&cg1, nb, "g1") && need(&ld, nb, "load")
            && sea_motors_on(&m, n, &tm, &sat, &tg, &vff, &vmax, &reach, &limp, 0, servo_rate)) {
        double *o = to.buf, *w = wo.buf;
        const double *p00 = c00.buf, *p01 = c01.buf, *p10 = c10.buf, *p11 = c11.buf,
                     *g0 = cg0.buf, *g1 = cg1.buf, *load = ld.buf;
        for (Py_ssize_t i = 0; i < n; i++) {
            double x0 = o[i], x1 = w[i];
            for (int s = 0; s < steps; s++) {
                sea_drive(&m, i, x0, h);
                double u = m.theta_m[i] + load[i];
                double y0 = (p00[i] * x0 + p01[i] * x1) + g0[i] * u;
                double y1 = (p10[i] * x0 + p11[i] * x1) + g1[i] * u;
                x0 = y0;
                x1 = y1;
                sea_backdrive(&m, i, x0);
            }
            o[i] = x0;
            w[i] = x1;
        }
        result = Py_NewRef(Py_None);
    }
    release(all, 16);
    return result;
}

static PyMethodDef methods[] = {
    {"end", end, METH_VARARGS, "SeaMotors.end's arithmetic, numpy's bits"},
    {"sensors", sensors, METH_VARARGS, "SeaMotors.sensors' arithmetic, numpy's bits"},
    {"ideal_period", ideal_period, METH_VARARGS,
     "IdealBackend.step's substeps without a limp joint, numpy's bits"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_motor",
                                    "The motor model's per-period arithmetic "
                                    "(sim/module/motor.py)", -1,
                                    methods};

PyMODINIT_FUNC PyInit__motor(void)
{
    return PyModule_Create(&module);
}
