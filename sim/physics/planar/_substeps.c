/* One control period of the planar snake's physics in compiled code: the substep loop of
 * sim/physics/planar/backend.py (PlanarBackend._step_numpy) and the peg contacts of
 * sim/physics/planar/contacts.py, with the same operations in the same order, so that both give
 * the
 * same bits. Each substep: the motor servo (sim/module/motor.py, SeaMotors.drive), the springs'
 * rest
 * angles, Chipmunk's step, the links' angles, the back-drive (SeaMotors.backdrive), and the
 * pegs' impulses on the links.
 *
 * Chipmunk is pymunk's own copy: sim/physics/planar/substeps.py hands over the addresses of its
 * functions (pymunk's cffi `lib`), so nothing here is linked against it and no header of it is
 * needed. The structures used by value are declared below as Chipmunk declares them.
 *
 * Compile without floating-point contraction (setup.py: -ffp-contract=off): numpy computes
 * a * b + c as two roundings, and so must this. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>

#include "motor.h"

#define MAX_LINKS 64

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
    double (*body_angular_velocity)(cpBody *);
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
    unsigned long long f[12];
    if (!PyArg_ParseTuple(args, "KKKKKKKKKKKK", &f[0], &f[1], &f[2], &f[3], &f[4], &f[5], &f[6],
                          &f[7], &f[8], &f[9], &f[10], &f[11]))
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
    cp.body_angular_velocity = (double (*)(cpBody *))(uintptr_t)f[11];
    cp.bound = 1;
    Py_RETURN_NONE;
}

/* A period's arguments (see period() below), as job_parse() takes them. */
typedef struct {
    Py_buffer springs, links, theta, theta_m, sat, acc, rest, state, target, vff, vmax, reach, limp;
    cpSpace *space;
    int steps, collect;
    double h;
    Py_ssize_t n, n_joints, n_links;
    sea_motors motors;
    long count; /* contacts counted */
} job_t;

#define JOB_BUFFERS(j)                                                                        \
    {&(j)->springs, &(j)->links, &(j)->theta, &(j)->theta_m, &(j)->sat, &(j)->acc, &(j)->rest, \
     &(j)->state, &(j)->target, &(j)->vff, &(j)->vmax, &(j)->reach, &(j)->limp}

static void job_release(job_t *j)
{
    Py_buffer *all[] = JOB_BUFFERS(j);
    for (size_t k = 0; k < sizeof(all) / sizeof(all[0]); k++)
        PyBuffer_Release(all[k]);
}

/* period(space, springs, links, steps, h, servo_rate, any_limp, collect,
 *        theta, theta_m, sat, acc, rest, state, target, velocity_ff, speed_limit, reach, limp)
 * -> contacts counted.  theta (n), theta_m (n), sat (n bools) and acc (n_links x 3) are
 * updated in place, rest (n_joints) is given the springs' last rest angles and state
 * (n_links x 2) the links' angles and angular velocities at the end; springs and
 * links are uintptr arrays of Chipmunk pointers. Module 2 j is in-plane joint j: its output
 * is links[j + 1] less links[j], its motor is spring j's rest. */
static int job_parse(job_t *j, PyObject *args)
{
    unsigned long long space_ptr;
    int any_limp;
    double servo_rate;
    if (!cp.bound) {
        PyErr_SetString(PyExc_RuntimeError, "bind() the Chipmunk functions first");
        return 0;
    }
    if (!PyArg_ParseTuple(args, "Ky*y*iddppw*w*w*w*w*w*y*y*y*y*y*", &space_ptr, &j->springs,
                          &j->links, &j->steps, &j->h, &servo_rate, &any_limp, &j->collect,
                          &j->theta, &j->theta_m, &j->sat, &j->acc, &j->rest, &j->state,
                          &j->target, &j->vff, &j->vmax, &j->reach, &j->limp))
        return 0;
    j->space = (cpSpace *)(uintptr_t)space_ptr;
    j->n_joints = j->springs.len / (Py_ssize_t)sizeof(uintptr_t);
    j->n_links = j->links.len / (Py_ssize_t)sizeof(uintptr_t);
    j->n = j->theta.len / (Py_ssize_t)sizeof(double);
    j->count = 0;
    if (j->n_links != j->n_joints + 1 || j->n != 2 * j->n_joints) {
        PyErr_SetString(PyExc_ValueError, "need n_links = n_joints + 1 and 2 n_joints modules");
    } else if (j->n_links > MAX_LINKS) {
        PyErr_SetString(PyExc_ValueError, "at most 64 links");
    } else if (sea_motors_on(&j->motors, j->n, &j->theta_m, &j->sat, &j->target, &j->vff,
                             &j->vmax, &j->reach, &j->limp, any_limp, servo_rate)
               && need(&j->acc, 3 * j->n_links * (Py_ssize_t)sizeof(double), "acc")
               && need(&j->rest, j->n_joints * (Py_ssize_t)sizeof(double), "rest")
               && need(&j->state, 2 * j->n_links * (Py_ssize_t)sizeof(double), "state")) {
        return 1;
    }
    job_release(j);
    return 0;
}

static void job_run(job_t *j)
{
    cpConstraint **spring = (cpConstraint **)j->springs.buf;
    cpBody **link = (cpBody **)j->links.buf;
    double *th = (double *)j->theta.buf, *rs = (double *)j->rest.buf, *m = j->motors.theta_m;
    double angle[MAX_LINKS];
    Py_ssize_t n = j->n, n_joints = j->n_joints, n_links = j->n_links;
    contacts_t contacts = {link, n_links, (double *)j->acc.buf, 0};
    for (int s = 0; s < j->steps; s++) {
        for (Py_ssize_t i = 0; i < n; i++)
            sea_drive(&j->motors, i, th[i], j->h);
        for (Py_ssize_t k = 0; k < n_joints; k++) {
            rs[k] = m[2 * k];
            cp.set_rest(spring[k], rs[k]);
        }
        cp.space_step(j->space, j->h);
        if (j->collect)
            cp.each_arbiter(j->space, on_arbiter, &contacts);
        for (Py_ssize_t l = 0; l < n_links; l++)
            angle[l] = cp.body_angle(link[l]);
        for (Py_ssize_t k = 0; k < n_joints; k++)
            th[2 * k] = angle[k + 1] - angle[k];
        for (Py_ssize_t i = 0; i < n; i++)
            sea_backdrive(&j->motors, i, th[i]);
    }
    j->count = contacts.count;
    double *state = (double *)j->state.buf;
    for (Py_ssize_t l = 0; l < n_links; l++) {
        state[2 * l] = cp.body_angle(link[l]);
        state[2 * l + 1] = cp.body_angular_velocity(link[l]);
    }
}

static PyObject *job_result(job_t *j) { return PyLong_FromLong(j->count); }

#include "worker.h"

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
    {"period", period, METH_VARARGS, "one control period of substeps (see job_parse's comment)"},
    {NULL, NULL, 0, NULL},
};

SEA_SUBSTEPS_MODULE("The planar snake's substep loop, compiled.", methods)
