/* The simulated firmware's per-SYNC arithmetic in compiled code (sim/module/firmware_kernel.py):
 * what
 * every module does at every SYNC when nothing trips, over all modules in one call instead of
 * some sixty numpy calls on arrays of 18.
 *
 * - quiet: the supervision of sim/module/supervision.py (Supervision.check) finds nothing: no
 * watchdog
 *   expired, no stuck output encoder, no winding over temperature. Then, as check() does, the
 *   output reading is kept for the next stuck-encoder comparison. When something does trip, it
 *   changes nothing and says so: the Python path then trips the modules, sends the FAULT frames
 *   and announces the states.
 * - feedback: every module's FEEDBACK payload (sim/module/reporting.py, Reporting._send_feedback
 * and
 *   status_bits), with the protocol's scaling, rounding (np.rint: to nearest, ties to even) and
 *   saturation (sea_modules/protocol/layout.py, _to_raw). A NaN value has no raw encoding in
 *   FEEDBACK: the Python path raises for it.
 * - apply: each module's servo command (sim/module/firmware.py, ModuleFirmware._apply).
 *
 * Each does numpy's operations in numpy's order, so both paths give the same bits
 * (tests/test_firmware_kernel.py); compile without floating-point contraction (setup.py). The
 * caller hands numpy arrays of the dtypes ModuleFirmware keeps (float64, int64 states and
 * cycles, bool masks); their sizes are checked here. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "motor.h" /* np_max, np_min, need */

/* sea_modules.protocol: State, Status, SafeMode; sim.module.signals: servo modes */
enum { BOOT, DISABLED, ENABLED, SAFE, FAULT, ESTOP, N_STATES };
enum { ST_ENABLED = 1, ST_FAULT = 2, ST_WATCHDOG = 4, ST_LIMIT = 8, ST_ESTOP = 16, ST_STALE = 32 };
enum { DAMPED_HOLD = 0 };
enum { LIMP = 0, POSITION = 1 };
#define OVER_TEMPERATURE_C 80.0 /* sim/module/supervision.py */
#define PLAUSIBLE 1.5
#define FEEDBACK_BYTES 8

static const int64_t STATE_BITS[N_STATES] = {0, 0, ST_ENABLED, 0, ST_FAULT, ST_ESTOP};

static void release(Py_buffer *b[], int k)
{
    for (int i = 0; i < k; i++)
        PyBuffer_Release(b[i]);
}

/* quiet(state, last_setpoint, watchdog_ms, enc_output, output, motor, torque_limit, spring_k,
 *       temperature, now) -> bool; with True, enc_output[:] = output. */
static PyObject *quiet(PyObject *self, PyObject *args)
{
    Py_buffer st, last, wd, enc, out, mot, tl, k, temp;
    double now;
    if (!PyArg_ParseTuple(args, "y*y*y*w*y*y*y*y*y*d", &st, &last, &wd, &enc, &out, &mot, &tl,
                          &k, &temp, &now))
        return NULL;
    Py_buffer *all[] = {&st, &last, &wd, &enc, &out, &mot, &tl, &k, &temp};
    Py_ssize_t n = st.len / (Py_ssize_t)sizeof(int64_t), nb = n * (Py_ssize_t)sizeof(double);
    PyObject *result = NULL;
    if (need(&last, nb, "last_setpoint") && need(&wd, nb, "watchdog_ms")
            && need(&enc, nb, "enc_output") && need(&out, nb, "output") && need(&mot, nb, "motor")
            && need(&tl, nb, "torque_limit") && need(&k, nb, "spring_k")
            && need(&temp, nb, "temperature")) {
        const int64_t *s = st.buf;
        const double *l = last.buf, *w = wd.buf, *o = out.buf, *m = mot.buf, *t = tl.buf,
                     *kk = k.buf, *c = temp.buf;
        double *e = enc.buf;
        int trip = 0;
        for (Py_ssize_t i = 0; i < n && !trip; i++) {
            int enabled = s[i] == ENABLED, driving = enabled || s[i] == SAFE;
            double idle = now - l[i];
            if (enabled && idle * 1000.0 > w[i] + 1e-9)
                trip = 1; /* the setpoint watchdog */
            else if (o[i] == e[i] && driving && fabs(m[i] - o[i]) > PLAUSIBLE * t[i] / kk[i])
                trip = 1; /* a stuck output encoder */
            else if (c[i] > OVER_TEMPERATURE_C && s[i] != FAULT && s[i] != ESTOP)
                trip = 1; /* the winding's temperature */
        }
        if (!trip)
            memcpy(e, o, (size_t)nb);
        result = PyBool_FromLong(!trip);
    }
    release(all, 9);
    return result;
}

static int16_t raw_i16(double v, double scale)
{
    /* _to_raw: min(max(rint(v / scale), lo), hi), lo and hi FEEDBACK's +-32767 */
    return (int16_t)np_min(np_max(nearbyint(v / scale), -32767.0), 32767.0);
}

static void put_i16(unsigned char *p, int16_t v)
{
    uint16_t u = (uint16_t)v;
    p[0] = (unsigned char)(u & 0xFF);
    p[1] = (unsigned char)(u >> 8);
}

/* feedback(payload, output, motor, spring_k, state, safe_watchdog, limited, saturated,
 *          fresh_setpoint, cycle, scales) -> bool: FEEDBACK for every module into payload
 * (8 bytes each); False (payload unspecified) when a value is NaN or a state unknown. */
static PyObject *feedback(PyObject *self, PyObject *args)
{
    Py_buffer pay, out, mot, k, st, swd, lim, sat, fresh, cyc, sc;
    if (!PyArg_ParseTuple(args, "w*y*y*y*y*y*y*y*y*y*y*", &pay, &out, &mot, &k, &st, &swd, &lim,
                          &sat, &fresh, &cyc, &sc))
        return NULL;
    Py_buffer *all[] = {&pay, &out, &mot, &k, &st, &swd, &lim, &sat, &fresh, &cyc, &sc};
    Py_ssize_t n = st.len / (Py_ssize_t)sizeof(int64_t), nb = n * (Py_ssize_t)sizeof(double);
    PyObject *result = NULL;
    if (need(&pay, n * FEEDBACK_BYTES, "payload") && need(&out, nb, "output")
            && need(&mot, nb, "motor") && need(&k, nb, "spring_k") && need(&swd, n, "safe_watchdog")
            && need(&lim, n, "limited") && need(&sat, n, "saturated") && need(&fresh, n, "fresh")
            && need(&cyc, n * (Py_ssize_t)sizeof(int64_t), "cycle")
            && need(&sc, 3 * (Py_ssize_t)sizeof(double), "scales")) {
        unsigned char *p = pay.buf;
        const double *o = out.buf, *m = mot.buf, *kk = k.buf, *scale = sc.buf;
        const int64_t *s = st.buf, *cy = cyc.buf;
        const unsigned char *w = swd.buf, *li = lim.buf, *sa = sat.buf, *f = fresh.buf;
        int ok = 1;
        for (Py_ssize_t i = 0; i < n && ok; i++, p += FEEDBACK_BYTES) {
            double deflection = m[i] - o[i], torque = kk[i] * deflection;
            if (isnan(o[i]) || isnan(deflection) || isnan(torque) || s[i] < 0 || s[i] >= N_STATES) {
                ok = 0;
                break;
            }
            int64_t bits = STATE_BITS[s[i]];
            if (w[i])
                bits |= ST_WATCHDOG;
            if (li[i] || (sa[i] && s[i] == ENABLED))
                bits |= ST_LIMIT;
            if (!f[i])
                bits |= ST_STALE;
            put_i16(p, raw_i16(o[i], scale[0]));
            put_i16(p + 2, raw_i16(deflection, scale[1]));
            put_i16(p + 4, raw_i16(torque, scale[2]));
            p[6] = (unsigned char)bits;
            p[7] = (unsigned char)cy[i];
        }
        result = PyBool_FromLong(ok);
    }
    release(all, 11);
    return result;
}

/* apply(state, setpoint, position_min, position_max, torque_ff, spring_k, hold, velocity_ff,
 *       safe_mode, limited, motor_target, mode, vff): ModuleFirmware._apply's arrays, the
 * last four written (bool, float64, int64, float64). */
static PyObject *apply(PyObject *self, PyObject *args)
{
    Py_buffer st, sp, pmin, pmax, tff, k, hold, vel, smode, lim, tgt, mode, vff;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*y*y*w*w*w*w*", &st, &sp, &pmin, &pmax, &tff, &k,
                          &hold, &vel, &smode, &lim, &tgt, &mode, &vff))
        return NULL;
    Py_buffer *all[] = {&st, &sp, &pmin, &pmax, &tff, &k, &hold, &vel, &smode, &lim, &tgt,
                        &mode, &vff};
    Py_ssize_t n = st.len / (Py_ssize_t)sizeof(int64_t), nb = n * (Py_ssize_t)sizeof(double);
    PyObject *result = NULL;
    if (need(&sp, nb, "setpoint") && need(&pmin, nb, "position_min")
            && need(&pmax, nb, "position_max") && need(&tff, nb, "torque_ff")
            && need(&k, nb, "spring_k") && need(&hold, nb, "hold") && need(&vel, nb, "velocity_ff")
            && need(&smode, nb, "safe_mode") && need(&lim, n, "limited")
            && need(&tgt, nb, "motor_target") && need(&mode, n * (Py_ssize_t)sizeof(int64_t), "mode")
            && need(&vff, nb, "vff")) {
        const int64_t *s = st.buf;
        const double *set = sp.buf, *lo = pmin.buf, *hi = pmax.buf, *ff = tff.buf, *kk = k.buf,
                     *h = hold.buf, *v = vel.buf, *sm = smode.buf;
        unsigned char *limited = lim.buf;
        double *target = tgt.buf, *velocity = vff.buf;
        int64_t *servo = mode.buf;
        for (Py_ssize_t i = 0; i < n; i++) {
            int enabled = s[i] == ENABLED;
            int safe_hold = s[i] == SAFE && sm[i] == DAMPED_HOLD;
            double clipped = np_min(np_max(set[i], lo[i]), hi[i]);
            limited[i] = enabled && clipped != set[i];
            target[i] = enabled ? clipped + ff[i] / kk[i] : h[i];
            servo[i] = (enabled || safe_hold) ? POSITION : LIMP;
            velocity[i] = enabled ? v[i] : 0.0;
        }
        Py_INCREF(Py_None);
        result = Py_None;
    }
    release(all, 13);
    return result;
}

static PyMethodDef methods[] = {
    {"quiet", quiet, METH_VARARGS, "whether supervision finds nothing at this SYNC (see above)"},
    {"feedback", feedback, METH_VARARGS, "every module's FEEDBACK payload (see above)"},
    {"apply", apply, METH_VARARGS, "every module's servo command (see above)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_firmware",
                                    "The simulated firmware's per-SYNC arithmetic.", -1, methods};

PyMODINIT_FUNC PyInit__firmware(void) { return PyModule_Create(&module); }
