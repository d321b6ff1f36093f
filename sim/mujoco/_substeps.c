/* One control period of the 3-D backend's physics in compiled code: the substep loop of
 * sim/mujoco/backend.py (MujocoBackend._step_numpy) with the same operations in the same order,
 * so that both give the same bits. Each substep: the platform's height (precomputed by the
 * caller), the motor servo (sim/substeps.h), the spring torque k (theta_m - theta) into
 * the actuators' ctrl, mj_step, the joint angles read back, the back-drive.
 *
 * mj_step is MuJoCo's own, from the library the Python bindings load: sim/mujoco/substeps.py
 * hands over its address and the addresses of the model and data (their `_address`), so
 * nothing here is linked against MuJoCo. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>

#include "substeps.h"

static void (*mj_step)(const void *, void *);

static PyObject *bind(PyObject *self, PyObject *args)
{
    unsigned long long step;
    if (!PyArg_ParseTuple(args, "K", &step))
        return NULL;
    mj_step = (void (*)(const void *, void *))(uintptr_t)step;
    Py_RETURN_NONE;
}

/* period(model, data, steps, h, servo_rate, any_limp, qpos, qadr, ctrl, k, mocap, slab_z,
 *        theta, theta_m, sat, target, velocity_ff, speed_limit, reach, limp)
 * qpos, ctrl and mocap are the MjData's own arrays (mocap and slab_z may be empty: no
 * platform; else mocap_pos[0, 2] = slab_z[s] before substep s). theta (n, the joint angles
 * qpos[qadr] on entry and at the end), theta_m and sat are updated in place. */
static PyObject *period(PyObject *self, PyObject *args)
{
    unsigned long long model, data;
    int steps, any_limp;
    double h, servo_rate;
    Py_buffer qpos, qadr, ctrl, k, mocap, slab_z, theta, theta_m, sat, target, vff, vmax, reach,
        limp;
    if (mj_step == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "bind() mj_step first");
        return NULL;
    }
    if (!PyArg_ParseTuple(args, "KKiddpw*y*w*y*w*y*w*w*w*y*y*y*y*y*", &model, &data, &steps, &h,
                          &servo_rate, &any_limp, &qpos, &qadr, &ctrl, &k, &mocap, &slab_z,
                          &theta, &theta_m, &sat, &target, &vff, &vmax, &reach, &limp))
        return NULL;
    Py_buffer *all[] = {&qpos, &qadr, &ctrl, &k, &mocap, &slab_z, &theta, &theta_m, &sat, &target,
                        &vff, &vmax, &reach, &limp};
    PyObject *result = NULL;
    Py_ssize_t n = theta.len / (Py_ssize_t)sizeof(double), nb = n * (Py_ssize_t)sizeof(double);
    Py_ssize_t nq = qpos.len / (Py_ssize_t)sizeof(double);
    sea_motors motors;
    if (!(sea_motors_on(&motors, n, &theta_m, &sat, &target, &vff, &vmax, &reach, &limp,
                        any_limp, servo_rate)
          && need(&qadr, n * (Py_ssize_t)sizeof(int64_t), "qadr") && need(&ctrl, nb, "ctrl")
          && need(&k, nb, "k")))
        goto done;
    if (slab_z.len && (slab_z.len != steps * (Py_ssize_t)sizeof(double)
                       || mocap.len < 3 * (Py_ssize_t)sizeof(double))) {
        PyErr_SetString(PyExc_ValueError, "slab_z: one height a substep, and a mocap body");
        goto done;
    }
    {
        const int64_t *adr = (const int64_t *)qadr.buf;
        for (Py_ssize_t i = 0; i < n; i++)
            if (adr[i] < 0 || adr[i] >= nq) {
                PyErr_SetString(PyExc_ValueError, "qadr outside qpos");
                goto done;
            }
        double *q = (double *)qpos.buf, *u = (double *)ctrl.buf, *th = (double *)theta.buf;
        const double *kk = (const double *)k.buf, *z = (const double *)slab_z.buf;
        double *mp = (double *)mocap.buf;
        const void *m = (const void *)(uintptr_t)model;
        void *d = (void *)(uintptr_t)data;
        Py_BEGIN_ALLOW_THREADS
        for (int s = 0; s < steps; s++) {
            if (slab_z.len)
                mp[2] = z[s];
            for (Py_ssize_t i = 0; i < n; i++) {
                sea_drive(&motors, i, th[i], h);
                u[i] = kk[i] * (motors.theta_m[i] - th[i]);
            }
            mj_step(m, d);
            for (Py_ssize_t i = 0; i < n; i++) {
                th[i] = q[adr[i]];
                sea_backdrive(&motors, i, th[i]);
            }
        }
        Py_END_ALLOW_THREADS
        result = Py_NewRef(Py_None);
    }
done:
    for (size_t j = 0; j < sizeof(all) / sizeof(all[0]); j++)
        PyBuffer_Release(all[j]);
    return result;
}

static PyMethodDef methods[] = {
    {"bind", bind, METH_VARARGS, "bind(mj_step's address)"},
    {"period", period, METH_VARARGS, "one control period of substeps (see the file's comment)"},
    {NULL, NULL, 0, NULL},
};

SEA_SUBSTEPS_MODULE("The 3-D backend's substep loop, compiled.", methods)
