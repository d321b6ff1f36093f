/* One control period of the planar snake's physics in compiled code: the substep loop of
 * sim/planar/backend.py (PlanarBackend._step_numpy) and the peg contacts of
 * sim/planar/contacts.py, with the same operations in the same order, so that both give the
 * same bits. Each substep: the motor servo (sim/motor.py, SeaMotors.drive), the springs' rest
 * angles, Chipmunk's step, the links' angles, the back-drive (SeaMotors.backdrive), and the
 * pegs' impulses on the links.
 *
 * Chipmunk is pymunk's own copy: sim/planar/substeps.py hands over the addresses of its
 * functions (pymunk's cffi `lib`), so nothing here is linked against it and no header of it is
 * needed. The structures used by value are declared below as Chipmunk declares them.
 *
 * Compile without floating-point contraction (setup.py: -ffp-contract=off): numpy computes
 * a * b + c as two roundings, and so must this. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>

#include "substeps.h"

typedef struct { double x, y; } cpVect;
typedef void cpSpace, cpBody, cpConstraint, cpArbiter;
typedef void (*arbiter_fn)(cpArbiter *, void *);

static struct {
    void (*space_step)(cpSpace *, double);
    void (*set_rest)(cpConstraint *, double);
    double (*body_angle)(cpBody *);
    void (*each_arbiter)(cpSpace *, arbiter_fn, void *);
    void (*arbiter_bodies)(cpArbiter *, cpBody **, cpBody **);
    cpVect (*total_impulse)(cpArbiter *);
    int (*count)(cpArbiter *);
    cpVect (*point_a)(cpArbiter *, int);
    cpVect (*point_b)(cpArbiter *, int);
    cpVect (*body_position)(cpBody *);
    cpVect (*local_to_world)(cpBody *, cpVect);
    int bound;
} cp;

typedef struct {
    cpBody **links;
    Py_ssize_t n_links;
    double *acc;      /* (n_links, 3): x and y impulse, moment about the origin */
    long count;       /* arbiters with contact points */
} contacts_t;

static int link_index(const contacts_t *c, cpBody *body)
{
    for (Py_ssize_t i = 0; i < c->n_links; i++)
        if (c->links[i] == body)
            return (int)i;
    return -1;
}

/* contacts.py's _sum for one arbiter: its total impulse is the one on body A. */
static void on_arbiter(cpArbiter *arb, void *data)
{
    contacts_t *c = (contacts_t *)data;
    if (cp.count(arb) <= 0)
        return;
    cpBody *a, *b;
    cp.arbiter_bodies(arb, &a, &b);
    int link = link_index(c, a), on_a = link >= 0;
    if (!on_a)
        link = link_index(c, b);
    if (link < 0)
        return; /* not a link's: cannot happen, the pegs are static */
    cpVect j = cp.total_impulse(arb);
    cpVect p = on_a ? cp.point_a(arb, 0) : cp.point_b(arb, 0);
    double sign = on_a ? 1.0 : -1.0;
    double jx = sign * j.x, jy = sign * j.y;
    double *acc = c->acc + 3 * link;
    acc[0] = acc[0] + jx;
    acc[1] = acc[1] + jy;
    double px_jy = p.x * jy, py_jx = p.y * jx;
    acc[2] = acc[2] + (px_jy - py_jx);
    c->count++;
}

static PyObject *bind(PyObject *self, PyObject *args)
{
    unsigned long long f[11];
    if (!PyArg_ParseTuple(args, "KKKKKKKKKKK", &f[0], &f[1], &f[2], &f[3], &f[4], &f[5], &f[6],
                          &f[7], &f[8], &f[9], &f[10]))
        return NULL;
    cp.space_step = (void (*)(cpSpace *, double))(uintptr_t)f[0];
    cp.set_rest = (void (*)(cpConstraint *, double))(uintptr_t)f[1];
    cp.body_angle = (double (*)(cpBody *))(uintptr_t)f[2];
    cp.each_arbiter = (void (*)(cpSpace *, arbiter_fn, void *))(uintptr_t)f[3];
    cp.arbiter_bodies = (void (*)(cpArbiter *, cpBody **, cpBody **))(uintptr_t)f[4];
    cp.total_impulse = (cpVect (*)(cpArbiter *))(uintptr_t)f[5];
    cp.count = (int (*)(cpArbiter *))(uintptr_t)f[6];
    cp.point_a = (cpVect (*)(cpArbiter *, int))(uintptr_t)f[7];
    cp.point_b = (cpVect (*)(cpArbiter *, int))(uintptr_t)f[8];
    cp.body_position = (cpVect (*)(cpBody *))(uintptr_t)f[9];
    cp.local_to_world = (cpVect (*)(cpBody *, cpVect))(uintptr_t)f[10];
    cp.bound = 1;
    Py_RETURN_NONE;
}

/* period(space, springs, links, steps, h, servo_rate, any_limp, collect,
 *        theta, theta_m, sat, acc, rest, target, velocity_ff, speed_limit, reach, limp)
 * -> contacts counted.  theta (n), theta_m (n), sat (n bools) and acc (n_links x 3) are
 * updated in place, rest (n_joints) is given the springs' last rest angles; springs and
 * links are uintptr arrays of Chipmunk pointers. Module 2 j is in-plane joint j: its output
 * is links[j + 1] less links[j], its motor is spring j's rest. */
static PyObject *period(PyObject *self, PyObject *args)
{
    unsigned long long space_ptr;
    int steps, any_limp, collect;
    double h, servo_rate;
    Py_buffer springs, links, theta, theta_m, sat, acc, rest, target, vff, vmax, reach, limp;
    if (!cp.bound) {
        PyErr_SetString(PyExc_RuntimeError, "bind() the Chipmunk functions first");
        return NULL;
    }
    if (!PyArg_ParseTuple(args, "Ky*y*iddppw*w*w*w*w*y*y*y*y*y*", &space_ptr, &springs, &links,
                          &steps, &h, &servo_rate, &any_limp, &collect, &theta, &theta_m, &sat,
                          &acc, &rest, &target, &vff, &vmax, &reach, &limp))
        return NULL;
    Py_buffer *all[] = {&springs, &links, &theta, &theta_m, &sat, &acc, &rest, &target, &vff, &vmax,
                        &reach, &limp};
    PyObject *result = NULL;
    Py_ssize_t n_joints = springs.len / (Py_ssize_t)sizeof(uintptr_t);
    Py_ssize_t n_links = links.len / (Py_ssize_t)sizeof(uintptr_t);
    Py_ssize_t n = theta.len / (Py_ssize_t)sizeof(double);
    sea_motors motors;
    if (n_links != n_joints + 1 || n != 2 * n_joints) {
        PyErr_SetString(PyExc_ValueError, "need n_links = n_joints + 1 and 2 n_joints modules");
        goto done;
    }
    if (!(sea_motors_on(&motors, n, &theta_m, &sat, &target, &vff, &vmax, &reach, &limp,
                        any_limp, servo_rate)
          && need(&acc, 3 * n_links * (Py_ssize_t)sizeof(double), "acc")
          && need(&rest, n_joints * (Py_ssize_t)sizeof(double), "rest")))
        goto done;
    {
        cpSpace *space = (cpSpace *)(uintptr_t)space_ptr;
        cpConstraint **spring = (cpConstraint **)springs.buf;
        cpBody **link = (cpBody **)links.buf;
        double *th = (double *)theta.buf, *rs = (double *)rest.buf, *m = motors.theta_m;
        double angle[64];
        contacts_t contacts = {link, n_links, (double *)acc.buf, 0};
        if (n_links > 64) {
            PyErr_SetString(PyExc_ValueError, "at most 64 links");
            goto done;
        }
        Py_BEGIN_ALLOW_THREADS
        for (int s = 0; s < steps; s++) {
            for (Py_ssize_t i = 0; i < n; i++)
                sea_drive(&motors, i, th[i], h);
            for (Py_ssize_t j = 0; j < n_joints; j++) {
                rs[j] = m[2 * j];
                cp.set_rest(spring[j], rs[j]);
            }
            cp.space_step(space, h);
            if (collect)
                cp.each_arbiter(space, on_arbiter, &contacts);
            for (Py_ssize_t l = 0; l < n_links; l++)
                angle[l] = cp.body_angle(link[l]);
            for (Py_ssize_t j = 0; j < n_joints; j++)
                th[2 * j] = angle[j + 1] - angle[j];
            for (Py_ssize_t i = 0; i < n; i++)
                sea_backdrive(&motors, i, th[i]);
        }
        Py_END_ALLOW_THREADS
        result = PyLong_FromLong(contacts.count);
    }
done:
    for (size_t k = 0; k < sizeof(all) / sizeof(all[0]); k++)
        PyBuffer_Release(all[k]);
    return result;
}

/* points(bodies, local_x, out): out[i] = the world position of the point (local_x[i], 0) of
 * body bodies[i], as pymunk's Body.local_to_world gives it (a body may repeat); local_x None:
 * the bodies' positions, as Body.position. */
static PyObject *points(PyObject *self, PyObject *args)
{
    Py_buffer bodies, out, local = {0};
    PyObject *local_obj;
    if (!cp.bound) {
        PyErr_SetString(PyExc_RuntimeError, "bind() the Chipmunk functions first");
        return NULL;
    }
    if (!PyArg_ParseTuple(args, "y*Ow*", &bodies, &local_obj, &out))
        return NULL;
    PyObject *result = NULL;
    Py_ssize_t n = bodies.len / (Py_ssize_t)sizeof(uintptr_t);
    if (local_obj != Py_None && PyObject_GetBuffer(local_obj, &local, PyBUF_SIMPLE) < 0)
        goto done;
    if (!need(&out, 2 * n * (Py_ssize_t)sizeof(double), "out")
        || (local.obj && !need(&local, n * (Py_ssize_t)sizeof(double), "local_x")))
        goto done;
    {
        cpBody **body = (cpBody **)bodies.buf;
        const double *x = (const double *)local.buf;
        double *o = (double *)out.buf;
        for (Py_ssize_t i = 0; i < n; i++) {
            cpVect p = x ? cp.local_to_world(body[i], (cpVect){x[i], 0.0})
                         : cp.body_position(body[i]);
            o[2 * i] = p.x;
            o[2 * i + 1] = p.y;
        }
    }
    result = Py_NewRef(Py_None);
done:
    PyBuffer_Release(&bodies);
    PyBuffer_Release(&out);
    if (local.obj)
        PyBuffer_Release(&local);
    return result;
}

static PyMethodDef methods[] = {
    {"points", points, METH_VARARGS, "points(bodies, local_x or None, out): world positions"},
    {"bind", bind, METH_VARARGS, "bind(*addresses): Chipmunk's functions, as integers"},
    {"period", period, METH_VARARGS, "one control period of substeps (see the file's comment)"},
    {NULL, NULL, 0, NULL},
};

SEA_SUBSTEPS_MODULE("The planar snake's substep loop, compiled.", methods)
