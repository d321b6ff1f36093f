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
    int bound;
} cp;

/* numpy's maximum and minimum: NaN in either gives NaN. */
static inline double np_max(double a, double b) { return (a >= b || a != a) ? a : b; }
static inline double np_min(double a, double b) { return (a <= b || a != a) ? a : b; }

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
    unsigned long long f[9];
    if (!PyArg_ParseTuple(args, "KKKKKKKKK", &f[0], &f[1], &f[2], &f[3], &f[4], &f[5], &f[6],
                          &f[7], &f[8]))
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
    cp.bound = 1;
    Py_RETURN_NONE;
}

static int need(Py_buffer *b, Py_ssize_t bytes, const char *name)
{
    if (b->len != bytes) {
        PyErr_Format(PyExc_ValueError, "%s: %zd bytes, expected %zd", name, b->len, bytes);
        return 0;
    }
    return 1;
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
    Py_ssize_t n = theta.len / (Py_ssize_t)sizeof(double), nb = n * (Py_ssize_t)sizeof(double);
    if (!(n_links == n_joints + 1 && n == 2 * n_joints && need(&theta_m, nb, "theta_m")
          && need(&sat, n, "sat") && need(&acc, 3 * n_links * (Py_ssize_t)sizeof(double), "acc")
          && need(&rest, n_joints * (Py_ssize_t)sizeof(double), "rest")
          && need(&target, nb, "target") && need(&vff, nb, "velocity_ff")
          && need(&vmax, nb, "speed_limit") && need(&reach, nb, "reach") && need(&limp, n, "limp"))) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "need n_links = n_joints + 1 and 2 n_joints modules");
        goto done;
    }
    {
        cpSpace *space = (cpSpace *)(uintptr_t)space_ptr;
        cpConstraint **spring = (cpConstraint **)springs.buf;
        cpBody **link = (cpBody **)links.buf;
        double *th = (double *)theta.buf, *m = (double *)theta_m.buf, *rs = (double *)rest.buf;
        const double *tg = (const double *)target.buf, *ff = (const double *)vff.buf;
        const double *vm = (const double *)vmax.buf, *rc = (const double *)reach.buf;
        const unsigned char *lp = (const unsigned char *)limp.buf;
        unsigned char *st = (unsigned char *)sat.buf;
        double angle[64];
        contacts_t contacts = {link, n_links, (double *)acc.buf, 0};
        if (n_links > 64) {
            PyErr_SetString(PyExc_ValueError, "at most 64 links");
            goto done;
        }
        Py_BEGIN_ALLOW_THREADS
        for (int s = 0; s < steps; s++) {
            for (Py_ssize_t i = 0; i < n; i++) { /* SeaMotors.drive */
                double rate = np_min(np_max(ff[i] + servo_rate * (tg[i] - m[i]), -vm[i]), vm[i]);
                double free_ = m[i] + rate * h;
                double held = np_min(np_max(free_, th[i] - rc[i]), th[i] + rc[i]);
                st[i] |= held != free_;
                m[i] = (any_limp && lp[i]) ? th[i] : held;
            }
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
            for (Py_ssize_t i = 0; i < n; i++) { /* SeaMotors.backdrive */
                double held = np_min(np_max(m[i], th[i] - rc[i]), th[i] + rc[i]);
                st[i] |= held != m[i];
                m[i] = (any_limp && lp[i]) ? th[i] : held;
            }
        }
        Py_END_ALLOW_THREADS
        result = PyLong_FromLong(contacts.count);
    }
done:
    for (size_t k = 0; k < sizeof(all) / sizeof(all[0]); k++)
        PyBuffer_Release(all[k]);
    return result;
}

static PyMethodDef methods[] = {
    {"bind", bind, METH_VARARGS, "bind(*addresses): Chipmunk's functions, as integers"},
    {"period", period, METH_VARARGS, "one control period of substeps (see the file's comment)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_substeps",
                                    "The planar snake's substep loop, compiled.", -1, methods};

PyMODINIT_FUNC PyInit__substeps(void) { return PyModule_Create(&module); }
