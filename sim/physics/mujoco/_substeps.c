/* One control period of the 3-D backend's physics in compiled code: the substep loop of
 * sim/physics/mujoco/backend.py (MujocoBackend._step_numpy) with the same operations in the same
 * order,
 * so that both give the same bits. Each substep: the platform's height (precomputed by the
 * caller), the motor servo (sim/module/motor.h), the spring torque k (theta_m - theta) into
 * the actuators' ctrl, mj_step, the joint angles read back, the back-drive.
 *
 * mj_step is MuJoCo's own, from the library the Python bindings load:
 * sim/physics/mujoco/substeps.py
 * hands over its address and the addresses of the model and data (their `_address`), so
 * nothing here is linked against MuJoCo. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>

#include "motor.h"

static void (*mj_step)(const void *, void *);

static PyObject *bind(PyObject *self, PyObject *args)
{
    unsigned long long step;
    if (!PyArg_ParseTuple(args, "K", &step))
        return NULL;
    mj_step = (void (*)(const void *, void *))(uintptr_t)step;
    Py_RETURN_NONE;
}

/* A period's arguments (see job_parse's comment), with the buffers it holds. */
typedef struct {
    Py_buffer qpos, qadr, ctrl, k, mocap, slab_z, theta, theta_m, sat, target, vff, vmax, reach,
        limp, sensordata, imu_adr, imu_sum;
    const void *model;
    void *data;
    int steps;
    double h;
    Py_ssize_t n;
    sea_motors motors;
} job_t;

static void job_release(job_t *j)
{
    Py_buffer *all[] = {&j->qpos, &j->qadr, &j->ctrl, &j->k, &j->mocap, &j->slab_z, &j->theta,
                        &j->theta_m, &j->sat, &j->target, &j->vff, &j->vmax, &j->reach, &j->limp,
                        &j->sensordata, &j->imu_adr, &j->imu_sum};
    for (size_t i = 0; i < sizeof(all) / sizeof(all[0]); i++)
        PyBuffer_Release(all[i]);
}

/* The first `count` int64 addresses of `adr` all index an array of `size` (else a
 * ValueError saying `what`). */
static int within(const Py_buffer *adr, Py_ssize_t count, Py_ssize_t size, const char *what)
{
    const int64_t *a = (const int64_t *)adr->buf;
    for (Py_ssize_t i = 0; i < count; i++)
        if (a[i] < 0 || a[i] >= size) {
            PyErr_SetString(PyExc_ValueError, what);
            return 0;
        }
    return 1;
}

/* period(model, data, steps, h, servo_rate, any_limp, qpos, qadr, ctrl, k, mocap, slab_z,
 *        theta, theta_m, sat, target, velocity_ff, speed_limit, reach, limp, sensordata,
 *        imu_adr, imu_sum)
 * qpos, ctrl, mocap and sensordata are the MjData's own arrays (mocap and slab_z may be
 * empty: no platform; else mocap_pos[0, 2] = slab_z[s] before substep s). theta (n, the joint
 * angles qpos[qadr] on entry and at the end), theta_m and sat are updated in place; after each
 * mj_step, imu_sum[m] += sensordata[imu_adr[m]] (the IMUs' readings summed over the substeps:
 * sim/physics/mujoco/backend.py averages them). */
static int job_parse(job_t *j, PyObject *args)
{
    unsigned long long model, data;
    int any_limp;
    double servo_rate;
    if (mj_step == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "bind() mj_step first");
        return 0;
    }
    if (!PyArg_ParseTuple(args, "KKiddpw*y*w*y*w*y*w*w*w*y*y*y*y*y*y*y*w*", &model, &data,
                          &j->steps, &j->h, &servo_rate, &any_limp, &j->qpos, &j->qadr, &j->ctrl,
                          &j->k, &j->mocap, &j->slab_z, &j->theta, &j->theta_m, &j->sat,
                          &j->target, &j->vff, &j->vmax, &j->reach, &j->limp, &j->sensordata,
                          &j->imu_adr, &j->imu_sum))
        return 0;
    j->model = (const void *)(uintptr_t)model;
    j->data = (void *)(uintptr_t)data;
    Py_ssize_t n = j->n = j->theta.len / (Py_ssize_t)sizeof(double);
    Py_ssize_t nb = n * (Py_ssize_t)sizeof(double), nq = j->qpos.len / (Py_ssize_t)sizeof(double);
    if (!(sea_motors_on(&j->motors, n, &j->theta_m, &j->sat, &j->target, &j->vff, &j->vmax,
                        &j->reach, &j->limp, any_limp, servo_rate)
          && need(&j->qadr, n * (Py_ssize_t)sizeof(int64_t), "qadr") && need(&j->ctrl, nb, "ctrl")
          && need(&j->k, nb, "k")))
        goto fail;
    if (j->slab_z.len && (j->slab_z.len != j->steps * (Py_ssize_t)sizeof(double)
                          || j->mocap.len < 3 * (Py_ssize_t)sizeof(double))) {
        PyErr_SetString(PyExc_ValueError, "slab_z: one height a substep, and a mocap body");
        goto fail;
    }
    Py_ssize_t m = j->imu_adr.len / (Py_ssize_t)sizeof(int64_t);
    Py_ssize_t ns = j->sensordata.len / (Py_ssize_t)sizeof(double);
    if (!(within(&j->qadr, n, nq, "qadr outside qpos")
          && need(&j->imu_sum, m * (Py_ssize_t)sizeof(double), "imu_sum")
          && within(&j->imu_adr, m, ns, "imu_adr outside sensordata")))
        goto fail;
    return 1;
fail:
    job_release(j);
    return 0;
}

static void job_run(job_t *j)
{
    const int64_t *adr = (const int64_t *)j->qadr.buf;
    double *q = (double *)j->qpos.buf, *u = (double *)j->ctrl.buf, *th = (double *)j->theta.buf;
    const double *kk = (const double *)j->k.buf, *z = (const double *)j->slab_z.buf;
    double *mp = (double *)j->mocap.buf;
    sea_motors *motors = &j->motors;
    Py_ssize_t n = j->n, m = j->imu_adr.len / (Py_ssize_t)sizeof(int64_t);
    const int64_t *sadr = (const int64_t *)j->imu_adr.buf;
    const double *sens = (const double *)j->sensordata.buf;
    double *sum = (double *)j->imu_sum.buf;
    for (int s = 0; s < j->steps; s++) {
        if (j->slab_z.len)
            mp[2] = z[s];
        for (Py_ssize_t i = 0; i < n; i++) {
            sea_drive(motors, i, th[i], j->h);
            u[i] = kk[i] * (motors->theta_m[i] - th[i]);
        }
        mj_step(j->model, j->data);
        for (Py_ssize_t i = 0; i < n; i++) {
            th[i] = q[adr[i]];
            sea_backdrive(motors, i, th[i]);
        }
        for (Py_ssize_t i = 0; i < m; i++)
            sum[i] += sens[sadr[i]];
    }
}

static PyObject *job_result(job_t *j) { return Py_NewRef(Py_None); }

#include "worker.h"

static PyMethodDef methods[] = {
    {"bind", bind, METH_VARARGS, "bind(mj_step's address)"},
    {"period", period, METH_VARARGS, "one control period of substeps (see job_parse's comment)"},
    {NULL, NULL, 0, NULL},
};

SEA_SUBSTEPS_MODULE("The 3-D backend's substep loop, compiled.", methods)
