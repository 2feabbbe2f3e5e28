/* The collision index's inner loop, compiled (planner.collision.ObstacleIndex wraps it).
 *
 * For each point: its voxel through the two-level table (a dense table of 4x4x4 bricks,
 * then the brick's own table of 64 voxels), then the signed distance to every cylinder
 * the voxel lists, and the smallest of those with what the caller put in out[i] (the
 * cap and the mounting planes). The same arithmetic as the numpy version it replaces
 * (ObstacleIndex._clearance_block until December 2026), without its per-pair
 * temporaries; the GIL is released, so the index's two threads run in parallel.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdint.h>

typedef struct {
    double origin[3], inv_voxel;
    int64_t dims[3], brick_dims[3];
    const int32_t *brick_table; /* (prod(brick_dims),) occupied brick number or -1 */
    const int32_t *voxel_table; /* (bricks, 64) slot in offsets or -1 */
    int64_t n_bricks, n_slots;
    const int64_t *offsets; /* (slots + 1,) into cyl_ids */
    const int32_t *cyl_ids;
    int64_t n_pairs, n_cyl;
    const double *starts, *axes, *lengths, *radii; /* (C, 3), (C, 3), (C,), (C,) */
} Index;

/* Slot of the point's voxel, or -1 where the voxel lists no solid or lies outside the grid. */
static inline int64_t slot_of(const Index *x, const double *p) {
    int64_t brick = 0, local = 0;
    for (int axis = 0; axis < 3; axis++) {
        double f = (p[axis] - x->origin[axis]) * x->inv_voxel;
        if (!(f >= 0.0 && f < (double)x->dims[axis])) return -1; /* NaN too */
        int64_t i = (int64_t)f; /* truncation is floor here, and f < dims keeps i inside */
        brick = brick * x->brick_dims[axis] + (i >> 2);
        local = (local << 2) | (i & 3);
    }
    int32_t found = x->brick_table[brick];
    return found < 0 ? -1 : x->voxel_table[(int64_t)found * 64 + local];
}

/* Signed distance of p to cylinder c, negative inside. */
static inline double signed_distance(const Index *x, const double *p, int64_t c) {
    const double *s = x->starts + 3 * c, *a = x->axes + 3 * c;
    double rx = p[0] - s[0], ry = p[1] - s[1], rz = p[2] - s[2];
    double t = rx * a[0] + ry * a[1] + rz * a[2];
    double rr = rx * rx + ry * ry + rz * rz - t * t;
    double radial = sqrt(rr > 0.0 ? rr : 0.0);
    double length = x->lengths[c];
    double dt = -t > t - length ? -t : t - length;
    if (dt < 0.0) dt = 0.0;
    double dr = radial - x->radii[c];
    if (dt == 0.0 && dr < 0.0) {
        double to_end = t < length - t ? t : length - t;
        return dr > -to_end ? dr : -to_end;
    }
    double drp = dr > 0.0 ? dr : 0.0;
    return sqrt(dt * dt + drp * drp);
}

static void clearance(const Index *x, const double *pts, int64_t n, double *out) {
    for (int64_t i = 0; i < n; i++) {
        const double *p = pts + 3 * i;
        int64_t slot = slot_of(x, p);
        if (slot < 0) continue;
        double best = out[i];
        for (int64_t k = x->offsets[slot]; k < x->offsets[slot + 1]; k++) {
            double d = signed_distance(x, p, x->cyl_ids[k]);
            if (d < best) best = d;
        }
        out[i] = best;
    }
}

/* ---- Python binding: an index object holds (and has checked) the tables; clearance() then trusts them ---- */

typedef struct {
    PyObject_HEAD
    Index x;
    Py_buffer tables[9]; /* brick_table, voxel_table, offsets, cyl_ids, starts, axes, lengths, radii, origin */
    int n_tables;
} VoxelIndex;

static void VoxelIndex_dealloc(VoxelIndex *self) {
    for (int m = 0; m < self->n_tables; m++) PyBuffer_Release(&self->tables[m]);
    self->n_tables = 0;
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int invalid(const char *message) {
    PyErr_SetString(PyExc_ValueError, message);
    return -1;
}

/* Every table must point inside the next one: a malformed index must not read out of bounds. */
static int check(const Index *x, int64_t n_voxel_rows) {
    for (int axis = 0; axis < 3; axis++)
        if (x->dims[axis] < 1 || x->brick_dims[axis] != (x->dims[axis] + 3) / 4)
            return invalid("dims must be >= 1 and brick_dims ceil(dims / 4)");
    if (x->brick_dims[0] * x->brick_dims[1] * x->brick_dims[2] != x->n_bricks)
        return invalid("brick_table must hold one entry per brick");
    for (int64_t b = 0; b < x->n_bricks; b++)
        if (x->brick_table[b] >= n_voxel_rows) return invalid("brick_table points past voxel_table");
    for (int64_t k = 0; k < 64 * n_voxel_rows; k++)
        if (x->voxel_table[k] >= x->n_slots) return invalid("voxel_table points past offsets");
    if (x->n_slots < 0 || x->offsets[0] < 0 || x->offsets[x->n_slots] > x->n_pairs)
        return invalid("offsets must run inside cyl_ids");
    for (int64_t s = 0; s < x->n_slots; s++)
        if (x->offsets[s + 1] < x->offsets[s]) return invalid("offsets must not decrease");
    for (int64_t k = 0; k < x->n_pairs; k++)
        if (x->cyl_ids[k] < 0 || x->cyl_ids[k] >= x->n_cyl) return invalid("cyl_ids holds a cylinder outside 0..C-1");
    return 0;
}

static int VoxelIndex_init(VoxelIndex *self, PyObject *args, PyObject *kwds) {
    Py_buffer *t = self->tables, dims, brick_dims;
    double voxel_m;
    if (self->n_tables) return invalid("a VoxelIndex is initialised once");
    memset(t, 0, sizeof(self->tables));
    if (!PyArg_ParseTuple(args, "y*dy*y*y*y*y*y*y*y*y*y*", &t[8], &voxel_m, &dims, &brick_dims, &t[0], &t[1], &t[2], &t[3], &t[4],
                          &t[5], &t[6], &t[7]))
        return -1;
    self->n_tables = 9;
    Index *x = &self->x;
    int ok = t[8].len == 3 * sizeof(double) && dims.len == 3 * sizeof(int64_t) && brick_dims.len == 3 * sizeof(int64_t);
    if (ok) {
        memcpy(x->origin, t[8].buf, sizeof(x->origin));
        memcpy(x->dims, dims.buf, sizeof(x->dims));
        memcpy(x->brick_dims, brick_dims.buf, sizeof(x->brick_dims));
    }
    PyBuffer_Release(&dims);
    PyBuffer_Release(&brick_dims);
    if (!ok) return invalid("expected origin float64 (3,), dims and brick_dims int64 (3,)");
    if (!(voxel_m > 0.0)) return invalid("voxel_m must be > 0");
    x->inv_voxel = 1.0 / voxel_m;
    x->brick_table = t[0].buf;
    x->n_bricks = t[0].len / (Py_ssize_t)sizeof(int32_t);
    x->voxel_table = t[1].buf;
    x->offsets = t[2].buf;
    x->n_slots = t[2].len / (Py_ssize_t)sizeof(int64_t) - 1;
    x->cyl_ids = t[3].buf;
    x->n_pairs = t[3].len / (Py_ssize_t)sizeof(int32_t);
    x->starts = t[4].buf;
    x->axes = t[5].buf;
    x->lengths = t[6].buf;
    x->radii = t[7].buf;
    x->n_cyl = t[6].len / (Py_ssize_t)sizeof(double);
    if (t[4].len != (Py_ssize_t)(3 * x->n_cyl * sizeof(double)) || t[5].len != t[4].len || t[7].len != t[6].len)
        return invalid("expected starts and axes float64 (C, 3), lengths and radii float64 (C,)");
    if (t[1].len % (Py_ssize_t)(64 * sizeof(int32_t))) return invalid("voxel_table must be int32 (bricks, 64)");
    return check(x, t[1].len / (Py_ssize_t)(64 * sizeof(int32_t)));
}

static PyObject *VoxelIndex_clearance(VoxelIndex *self, PyObject *args) {
    Py_buffer pts = {0}, out = {0};
    if (!self->n_tables) {
        PyErr_SetString(PyExc_ValueError, "the VoxelIndex is not initialised");
        return NULL;
    }
    if (!PyArg_ParseTuple(args, "y*w*", &pts, &out)) return NULL;
    int64_t n = out.len / (Py_ssize_t)sizeof(double);
    if (out.len % (Py_ssize_t)sizeof(double) || pts.len != (Py_ssize_t)(3 * n * sizeof(double))) {
        PyBuffer_Release(&pts);
        PyBuffer_Release(&out);
        PyErr_SetString(PyExc_ValueError, "expected pts float64 (N, 3) and out float64 (N,)");
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS;
    clearance(&self->x, pts.buf, n, out.buf);
    Py_END_ALLOW_THREADS;
    PyBuffer_Release(&pts);
    PyBuffer_Release(&out);
    Py_RETURN_NONE;
}

static PyMethodDef VoxelIndex_methods[] = {
    {"clearance", (PyCFunction)VoxelIndex_clearance, METH_VARARGS,
     "clearance(pts, out) -> None: out[i] = min(out[i], the signed distance of pts[i] to every cylinder its voxel lists)."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject VoxelIndexType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "planner._clearance.VoxelIndex",
    .tp_doc = "VoxelIndex(origin, voxel_m, dims, brick_dims, brick_table, voxel_table, offsets, cyl_ids, starts, axes, "
              "lengths, radii): the collision index's tables, checked once and held.",
    .tp_basicsize = sizeof(VoxelIndex),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)VoxelIndex_init,
    .tp_dealloc = (destructor)VoxelIndex_dealloc,
    .tp_methods = VoxelIndex_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_clearance",
    .m_doc = "The collision index's inner loop (planner.collision.ObstacleIndex wraps it).",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__clearance(void) {
    if (PyType_Ready(&VoxelIndexType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    Py_INCREF(&VoxelIndexType);
    if (PyModule_AddObject(m, "VoxelIndex", (PyObject *)&VoxelIndexType) < 0) {
        Py_DECREF(&VoxelIndexType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
