/* A control period in compiled code, run in the caller's thread or in a thread of its own.
 * Included by sim/physics/planar/_substeps.c and sim/physics/mujoco/_substeps.c after their job,
 * which is:
 *   job_t                      a period's arguments, with the buffers it holds;
 *   int job_parse(job_t *, PyObject *args)  1, the buffers held, or 0 with an exception set
 *                                           and nothing held;
 *   void job_run(job_t *)      the period itself: no Python API, so it runs without the GIL;
 *   PyObject *job_result(job_t *)  its result, a new reference;
 *   void job_release(job_t *)  lets go of the buffers.
 * This defines, from them:
 *   period(*args)   parse, run without the GIL, release: the result;
 *   Worker()        a thread of its own for one period at a time: start(*args) hands a
 *                   period over and returns at once, so the caller's work overlaps the
 *                   physics; wait() waits for the period to end and gives its result. While a
 *                   period runs, nothing may touch the buffers or the engine it steps
 *                   (sim/bus/overlap.py sees to that).
 * The thread is Python's (PyThread, so it builds wherever CPython does) and never holds the
 * GIL. */

#ifndef SEA_WORKER_H
#define SEA_WORKER_H

#include "pythread.h"

static PyObject *period(PyObject *self, PyObject *args)
{
    job_t job;
    if (!job_parse(&job, args))
        return NULL;
    Py_BEGIN_ALLOW_THREADS
    job_run(&job);
    Py_END_ALLOW_THREADS
    PyObject *result = job_result(&job);
    job_release(&job);
    return result;
}

typedef struct {
    PyObject_HEAD
    PyThread_type_lock go;   /* held until a period is handed over */
    PyThread_type_lock done; /* held until it has run */
    unsigned long started;   /* periods handed over */
    unsigned long finished;  /* periods run (written by the worker's thread) */
    int busy;                /* a period was started and not waited for */
    int quit;                /* the thread is to end */
    int thread;              /* the thread was started */
    job_t job;
} Worker;

/* Waking a sleeping thread costs some 30 us on this project's virtual machines, as much as a
 * fifth of a period. The worker's own wake-up is hidden behind the caller's work, but a
 * caller that waits for the period would pay it again at the end; so the caller first watches
 * the worker's counter for up to SPIN_US, giving the core away (sched_yield) to anything else
 * that wants it, and only then sleeps on the lock. The worker sleeps between periods: spinning
 * there would keep a core busy that the log's writer or another trial can use. The locks
 * carry every hand-over, so where the counter cannot be watched (no GCC atomics) the locks
 * alone do it, only slower. */
#define SPIN_US 2000

#if defined(__GNUC__) && !defined(_WIN32)
#include <sched.h>
#include <time.h>
static double now_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e6 + t.tv_nsec * 1e-3;
}
/* Until *counter reaches `until` or SPIN_US pass. */
static void spin_for(unsigned long *counter, unsigned long until)
{
    double end = 0.0;
    for (int i = 0; __atomic_load_n(counter, __ATOMIC_ACQUIRE) != until; i++) {
        if ((i & 63) == 63) {
            double t = now_us();
            if (end == 0.0)
                end = t + SPIN_US;
            else if (t > end)
                return;
            sched_yield();
        }
    }
}
#define PUBLISH(counter, value) __atomic_store_n(counter, value, __ATOMIC_RELEASE)
#else
static void spin_for(unsigned long *counter, unsigned long until) {}
#define PUBLISH(counter, value) (*(counter) = (value))
#endif

static void worker_main(void *arg)
{
    Worker *w = (Worker *)arg;
    unsigned long ran = 0;
    for (;;) {
        PyThread_acquire_lock(w->go, WAIT_LOCK);
        if (w->quit)
            break;
        job_run(&w->job);
        PUBLISH(&w->finished, ++ran);
        PyThread_release_lock(w->done);
    }
    PyThread_release_lock(w->done);
}

/* With the GIL: wait for the running period, letting others run meanwhile. */
static void worker_join(Worker *w)
{
    Py_BEGIN_ALLOW_THREADS
    spin_for(&w->finished, w->started);
    PyThread_acquire_lock(w->done, WAIT_LOCK);
    Py_END_ALLOW_THREADS
}

static PyObject *worker_new(PyTypeObject *type, PyObject *args, PyObject *kwargs)
{
    if (PyTuple_GET_SIZE(args) || (kwargs && PyDict_GET_SIZE(kwargs))) {
        PyErr_SetString(PyExc_TypeError, "Worker() takes no arguments");
        return NULL;
    }
    Worker *w = (Worker *)type->tp_alloc(type, 0);
    if (w == NULL)
        return NULL;
    w->go = PyThread_allocate_lock();
    w->done = PyThread_allocate_lock();
    if (w->go == NULL || w->done == NULL) {
        Py_DECREF(w);
        return PyErr_NoMemory();
    }
    PyThread_acquire_lock(w->go, NOWAIT_LOCK);
    PyThread_acquire_lock(w->done, NOWAIT_LOCK);
    if (PyThread_start_new_thread(worker_main, w) == PYTHREAD_INVALID_THREAD_ID) {
        Py_DECREF(w);
        PyErr_SetString(PyExc_RuntimeError, "cannot start the worker's thread");
        return NULL;
    }
    w->thread = 1;
    return (PyObject *)w;
}

static void worker_dealloc(Worker *w)
{
    if (w->thread) {
        if (w->busy) {
            worker_join(w);
            job_release(&w->job);
        }
        w->quit = 1;
        PyThread_release_lock(w->go);
        Py_BEGIN_ALLOW_THREADS
        PyThread_acquire_lock(w->done, WAIT_LOCK);
        Py_END_ALLOW_THREADS
    }
    if (w->go)
        PyThread_free_lock(w->go);
    if (w->done)
        PyThread_free_lock(w->done);
    Py_TYPE(w)->tp_free((PyObject *)w);
}

static PyObject *worker_start(Worker *w, PyObject *args)
{
    if (w->busy) {
        PyErr_SetString(PyExc_RuntimeError, "a period is running: wait() for it first");
        return NULL;
    }
    if (!job_parse(&w->job, args))
        return NULL;
    w->busy = 1;
    w->started++;
    PyThread_release_lock(w->go);
    Py_RETURN_NONE;
}

static PyObject *worker_wait(Worker *w, PyObject *unused)
{
    if (!w->busy) {
        PyErr_SetString(PyExc_RuntimeError, "no period is running");
        return NULL;
    }
    worker_join(w);
    w->busy = 0;
    PyObject *result = job_result(&w->job);
    job_release(&w->job);
    return result;
}

static PyObject *worker_busy(Worker *w, void *unused) { return PyBool_FromLong(w->busy); }

static PyMethodDef worker_methods[] = {
    {"start", (PyCFunction)worker_start, METH_VARARGS,
     "start(*period's arguments): run the period in the worker's thread; returns at once"},
    {"wait", (PyCFunction)worker_wait, METH_NOARGS,
     "wait(): wait for the started period to end; its result"},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef worker_getset[] = {
    {"busy", (getter)worker_busy, NULL, "a period was started and not waited for", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject WorkerType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "_substeps.Worker",
    .tp_basicsize = sizeof(Worker),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A thread of its own that runs one control period at a time (sim/physics/worker.h).",
    .tp_new = worker_new,
    .tp_dealloc = (destructor)worker_dealloc,
    .tp_methods = worker_methods,
    .tp_getset = worker_getset,
};

/* The extension module `_substeps` with these methods and the Worker type. */
#define SEA_SUBSTEPS_MODULE(doc, methods)                                                     \
    static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_substeps", doc, -1, methods,  \
                                        NULL, NULL, NULL, NULL};                              \
    PyMODINIT_FUNC PyInit__substeps(void)                                                     \
    {                                                                                         \
        if (PyType_Ready(&WorkerType) < 0)                                                    \
            return NULL;                                                                      \
        PyObject *m = PyModule_Create(&module);                                               \
        if (m == NULL)                                                                        \
            return NULL;                                                                      \
        if (PyModule_AddObjectRef(m, "Worker", (PyObject *)&WorkerType) < 0) {                \
            Py_DECREF(m);                                                                     \
            return NULL;                                                                      \
        }                                                                                     \
        return m;                                                                             \
    }

#endif
