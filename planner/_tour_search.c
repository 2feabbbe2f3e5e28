/* The order's local search and iterated local search, compiled (planner.tour_search wraps it).
 *
 * The tour is an open path over nodes with two ends each (equal points for a fitting):
 * endpoint id k is node k's end a, k + n its end b. A node at tour position p is
 * entered at end b when rev[p] is set. Transit edge e_i joins exit(i - 1) and
 * entry(i); position -1 is the start. A node's own a-b edge is forced: moves flip a
 * node's direction of travel but never cut it (DESIGN.md section 5).
 *
 * Moves, all on candidate neighbour lists (CSR: near_idx[near_ptr[e] .. near_ptr[e + 1]]):
 * 2-opt (a reversal), Or-opt (a block of up to MAX_BLOCK nodes moved either way round),
 * Or-3opt (cut one edge and splice in a segment of any length whose ends are
 * neighbours of the cut's ends). The kicks are local double bridges (A C B D from
 * A B C D) followed by a local search from the cut points without Or-3opt, kept when
 * the path got shorter or longer by less than a tolerance; the shortest path seen is
 * the result. The random numbers come from splitmix64 with the caller's seed, so the
 * same problem gives the same path on every machine.
 *
 * Python wrote these moves first (planner/ordering.py up to December 2026); this is
 * that search with the same moves and acceptance, about 25 times faster per kick.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define MAX_BLOCK 3
#define EPS 1e-12

typedef struct {
    int n;
    const double *pts;  /* (2n, 3) */
    double start[3];
    int *order;          /* (n,) */
    unsigned char *rev;  /* (n,) */
    int *pos;            /* (n,) position of each node */
    const int *near_ptr; /* (2n + 1,) */
    const int *near_idx;
    const int *start_near;
    int n_start_near;
    double change_m;     /* sum of the length changes since the caller reset it */
    int dirty_lo, dirty_hi; /* positions changed since the caller reset them (lo > hi: none) */
    /* scratch */
    int *block_order;
    unsigned char *block_rev;
    int *stamp; /* (2n,) Or-3opt candidate de-duplication */
    int stamp_now;
    int max_cands;
    int *queue;
    unsigned char *queued;
} Tour;

typedef struct {
    int p;
    const double *other; /* P (before an entry) or N (after an exit; NULL past the end) */
    double link, to_a, to_b;
} Cand;

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static inline double dist(const double *a, const double *b) {
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

static inline const double *entry_pt(const Tour *t, int p) {
    if (p < 0) return t->start;
    int k = t->order[p];
    return t->pts + 3 * (t->rev[p] ? k + t->n : k);
}

static inline const double *exit_pt(const Tour *t, int p) {
    if (p < 0) return t->start;
    int k = t->order[p];
    return t->pts + 3 * (t->rev[p] ? k : k + t->n);
}

static inline int entry_id(const Tour *t, int p) { return t->order[p] + (t->rev[p] ? t->n : 0); }
static inline int exit_id(const Tour *t, int p) { return t->order[p] + (t->rev[p] ? 0 : t->n); }

static inline double edge(const Tour *t, int i) { return i < t->n ? dist(exit_pt(t, i - 1), entry_pt(t, i)) : 0.0; }

/* Tour position of endpoint e, and whether the path enters its node there. */
static inline int role(const Tour *t, int e, int *is_entry) {
    int p = t->pos[e % t->n];
    *is_entry = (e >= t->n) == (t->rev[p] != 0);
    return p;
}

static void refresh(Tour *t, int lo, int hi) {
    if (lo < 0) lo = 0;
    if (hi > t->n - 1) hi = t->n - 1;
    for (int p = lo; p <= hi; p++) t->pos[t->order[p]] = p;
}

static void mark(Tour *t, int lo, int hi) {
    if (lo < t->dirty_lo) t->dirty_lo = lo;
    if (hi > t->dirty_hi) t->dirty_hi = hi;
}

/* Reverse positions i..j inclusive: each node's direction flips. */
static void reverse_range(Tour *t, int i, int j) {
    if (j < i) return;
    int a = i, b = j;
    while (a < b) {
        int o = t->order[a];
        t->order[a] = t->order[b];
        t->order[b] = o;
        unsigned char r = t->rev[a];
        t->rev[a] = !t->rev[b];
        t->rev[b] = !r;
        a++;
        b--;
    }
    if (a == b) t->rev[a] = !t->rev[a];
    refresh(t, i, j);
    mark(t, i, j);
}

/* Move positions i..i+len-1 to just after position g (g outside the block), flipped if asked. */
static void move_block(Tour *t, int i, int len, int g, int flip) {
    for (int m = 0; m < len; m++) {
        int src = flip ? i + len - 1 - m : i + m;
        t->block_order[m] = t->order[src];
        t->block_rev[m] = flip ? !t->rev[src] : t->rev[src];
    }
    int ins;
    if (g < i) {
        int count = i - (g + 1);
        memmove(t->order + g + 1 + len, t->order + g + 1, (size_t)count * sizeof(int));
        memmove(t->rev + g + 1 + len, t->rev + g + 1, (size_t)count);
        ins = g + 1;
    } else {
        int count = g + 1 - (i + len);
        memmove(t->order + i, t->order + i + len, (size_t)count * sizeof(int));
        memmove(t->rev + i, t->rev + i + len, (size_t)count);
        ins = g + 1 - len;
    }
    memcpy(t->order + ins, t->block_order, (size_t)len * sizeof(int));
    memcpy(t->rev + ins, t->block_rev, (size_t)len);
    int lo = i < ins ? i : ins;
    int hi = (i > ins ? i : ins) + len - 1;
    refresh(t, lo, hi);
    mark(t, lo, hi);
}

static inline const int *near_of(const Tour *t, int e, int *count) {
    *count = t->near_ptr[e + 1] - t->near_ptr[e];
    return t->near_idx + t->near_ptr[e];
}

/* Best-first 2-opt on edge e_i with candidates near both its ends; 1 and the changed range if a move was made. */
static int two_opt(Tour *t, int i, int *lo, int *hi) {
    int n = t->n, count, is_entry;
    const double *a = exit_pt(t, i - 1), *b = entry_pt(t, i);
    double dab = dist(a, b);
    const int *cands = i == 0 ? t->start_near : near_of(t, exit_id(t, i - 1), &count);
    if (i == 0) count = t->n_start_near;
    for (int m = 0; m < count; m++) { /* new edge (a, c): c must be an exit */
        int q = role(t, cands[m], &is_entry);
        if (is_entry) continue;
        if (q >= i) { /* reverse i..q */
            double delta = dist(a, exit_pt(t, q)) + (q + 1 < n ? dist(b, entry_pt(t, q + 1)) : 0.0) - dab - edge(t, q + 1);
            if (delta < -EPS) {
                t->change_m += delta;
                reverse_range(t, i, q);
                *lo = i, *hi = q;
                return 1;
            }
        } else if (q + 1 <= i - 1) { /* reverse q+1..i-1 */
            double delta = dist(exit_pt(t, q), a) + dist(entry_pt(t, q + 1), b) - edge(t, q + 1) - dab;
            if (delta < -EPS) {
                t->change_m += delta;
                reverse_range(t, q + 1, i - 1);
                *lo = q + 1, *hi = i - 1;
                return 1;
            }
        }
    }
    cands = near_of(t, entry_id(t, i), &count);
    for (int m = 0; m < count; m++) { /* new edge (b, c): c must be an entry */
        int q = role(t, cands[m], &is_entry);
        if (!is_entry) continue;
        if (q > i) { /* reverse i..q-1 */
            double delta = dist(a, exit_pt(t, q - 1)) + dist(b, entry_pt(t, q)) - dab - edge(t, q);
            if (delta < -EPS) {
                t->change_m += delta;
                reverse_range(t, i, q - 1);
                *lo = i, *hi = q - 1;
                return 1;
            }
        } else if (q < i) { /* reverse q..i-1 */
            double delta = dist(exit_pt(t, q - 1), a) + dist(entry_pt(t, q), b) - edge(t, q) - dab;
            if (delta < -EPS) {
                t->change_m += delta;
                reverse_range(t, q, i - 1);
                *lo = q, *hi = i - 1;
                return 1;
            }
        }
    }
    return 0;
}

/* Move the block starting at position i (1..MAX_BLOCK nodes) next to a neighbour of either of its ends, either way round. */
static int or_opt(Tour *t, int i, int *lo, int *hi) {
    int n = t->n;
    for (int len = 1; len <= MAX_BLOCK; len++) {
        int j = i + len - 1;
        if (j >= n) break;
        const double *prev_out = exit_pt(t, i - 1), *b = entry_pt(t, i), *e = exit_pt(t, j);
        int has_next = j + 1 < n;
        const double *next = has_next ? entry_pt(t, j + 1) : NULL;
        double gain = dist(prev_out, b) + (has_next ? dist(e, next) - dist(prev_out, next) : 0.0);
        for (int side = 0; side < 2; side++) {
            int near_entry = side == 0, count;
            const int *cands = near_of(t, near_entry ? entry_id(t, i) : exit_id(t, j), &count);
            for (int m = 0; m < count; m++) {
                int is_entry;
                int q = role(t, cands[m], &is_entry);
                int g, flip; /* the insertion edge is (exit(g), entry(g + 1)) */
                if (near_entry) {
                    g = is_entry ? q - 1 : q;
                    flip = is_entry;
                } else {
                    g = is_entry ? q - 1 : q;
                    flip = !is_entry;
                }
                if (i - 1 <= g && g <= j) continue;
                const double *g_out = exit_pt(t, g);
                int has_in = g + 1 < n;
                const double *first = flip ? e : b, *last = flip ? b : e;
                double cost = dist(g_out, first);
                if (has_in) {
                    const double *g_in = entry_pt(t, g + 1);
                    cost += dist(last, g_in) - dist(g_out, g_in);
                }
                if (cost - gain < -EPS) {
                    t->change_m += cost - gain;
                    move_block(t, i, len, g, flip);
                    *lo = i < g ? i : g;
                    *hi = j > g + 1 ? j : g + 1;
                    return 1;
                }
            }
        }
    }
    return 0;
}

/* Or-3opt: cut edge e_i = (A, B) and splice in a segment of any length, either way round; the segment's first
 * pose is a neighbour of A and its last one of B (or the other way round, reversed). */
static int segment_insertion(Tour *t, int i, Cand *starts, Cand *ends, int *seen, int *lo, int *hi) {
    int n = t->n;
    if (i >= n) return 0;
    const double *A = exit_pt(t, i - 1), *B = entry_pt(t, i);
    double dab = dist(A, B);
    int count_a, count_b;
    const int *near_a = i == 0 ? t->start_near : near_of(t, exit_id(t, i - 1), &count_a);
    if (i == 0) count_a = t->n_start_near;
    const int *near_b = near_of(t, entry_id(t, i), &count_b);
    int n_starts = 0, n_ends = 0, n_seen = 0;
    t->stamp_now++;
    /* A and B are joined by an edge, so each one's neighbours serve for the other too. A segment runs from an
     * entry (P before it) to an exit (N after it). seen: +1 + index for a start, -1 - index for an end. */
    for (int m = 0; m < count_a + count_b; m++) {
        int cand = m < count_a ? near_a[m] : near_b[m - count_a];
        if (t->stamp[cand] == t->stamp_now) continue;
        t->stamp[cand] = t->stamp_now;
        int is_entry;
        int p = role(t, cand, &is_entry);
        const double *pt = t->pts + 3 * cand;
        if (is_entry) {
            const double *before = exit_pt(t, p - 1);
            starts[n_starts] = (Cand){p, before, dist(before, pt), dist(A, pt), dist(pt, B)};
            seen[n_seen++] = 1 + n_starts++;
        } else {
            const double *after = p + 1 < n ? entry_pt(t, p + 1) : NULL;
            ends[n_ends] = (Cand){p, after, after ? dist(pt, after) : 0.0, dist(A, pt), dist(pt, B)};
            seen[n_seen++] = -1 - n_ends++;
        }
    }
    for (int s = 0; s < n_seen; s++) {
        int is_entry = seen[s] > 0;
        int k = is_entry ? seen[s] - 1 : -seen[s] - 1;
        int others = is_entry ? n_ends : n_starts;
        for (int o = 0; o < others; o++) {
            const Cand *sq = &starts[is_entry ? k : o];
            const Cand *er = &ends[is_entry ? o : k];
            int q = sq->p, r = er->p;
            if (r < q || !(i < q || i > r + 1)) continue;
            double removed = sq->link + er->link + dab;
            double added = (er->other ? dist(sq->other, er->other) : 0.0) + (is_entry ? sq->to_a + er->to_b : er->to_a + sq->to_b);
            if (added - removed < -EPS) {
                t->change_m += added - removed;
                move_block(t, q, r - q + 1, i - 1, !is_entry);
                *lo = q < i - 1 ? q : i - 1;
                *hi = r + 1 > i ? r + 1 : i;
                return 1;
            }
        }
    }
    return 0;
}

typedef struct {
    Cand *starts, *ends;
    int *seen;
} Or3Scratch;

/* The moves from the nodes seeds until none helps or the deadline passes; 1 if any move was made (the positions
 * changed are in the tour's dirty range). */
static int local_search(Tour *t, const int *seeds, int n_seeds, double deadline, int or3, Or3Scratch *s) {
    int n = t->n, head = 0, size = 0, moved = 0;
    for (int m = 0; m < n_seeds; m++) {
        int node = seeds[m];
        if (!t->queued[node]) {
            t->queued[node] = 1;
            t->queue[(head + size++) % n] = node;
        }
    }
    long steps = 0;
    while (size > 0) {
        steps++;
        if (steps % 256 == 0 && now_s() > deadline) {
            while (size > 0) { /* leave the flags clear for the next call */
                t->queued[t->queue[head]] = 0;
                head = (head + 1) % n;
                size--;
            }
            break;
        }
        int node = t->queue[head];
        head = (head + 1) % n;
        size--;
        t->queued[node] = 0;
        int p = t->pos[node], lo = 0, hi = 0;
        int changed = two_opt(t, p, &lo, &hi) || (p + 1 < n && two_opt(t, p + 1, &lo, &hi)) || or_opt(t, p, &lo, &hi) ||
                      (or3 && (segment_insertion(t, p, s->starts, s->ends, s->seen, &lo, &hi) ||
                               segment_insertion(t, p + 1, s->starts, s->ends, s->seen, &lo, &hi)));
        if (!changed) continue;
        moved = 1;
        int around[5] = {lo - 1, lo, hi, hi + 1, p};
        for (int m = 0; m < 5; m++) {
            int q = around[m];
            if (q >= 0 && q < n && !t->queued[t->order[q]]) {
                t->queued[t->order[q]] = 1;
                t->queue[(head + size++) % n] = t->order[q];
            }
        }
        if (!t->queued[node]) {
            t->queued[node] = 1;
            t->queue[(head + size++) % n] = node;
        }
    }
    return moved;
}

static inline uint64_t splitmix64(uint64_t *state) {
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* Uniform in 0..bound-1 (bound >= 1), without modulo bias. */
static inline int below(uint64_t *state, int bound) {
    uint64_t limit = UINT64_MAX - UINT64_MAX % (uint64_t)bound;
    uint64_t x;
    do x = splitmix64(state);
    while (x >= limit);
    return (int)(x % (uint64_t)bound);
}

/* Iterated local search; returns the kicks kept. The tour ends on the shortest path seen. */
static long kick_search(Tour *t, long kicks, uint64_t seed, double tolerance_m, int span, double deadline, Or3Scratch *s,
                        int *kept_out) {
    int n = t->n;
    size_t bytes_o = (size_t)n * sizeof(int);
    int *saved_order = malloc(bytes_o), *best_order = malloc(bytes_o);
    unsigned char *saved_rev = malloc((size_t)n), *best_rev = malloc((size_t)n);
    if (!saved_order || !best_order || !saved_rev || !best_rev) {
        free(saved_order), free(best_order), free(saved_rev), free(best_rev);
        return -1;
    }
    memcpy(saved_order, t->order, bytes_o), memcpy(best_order, t->order, bytes_o);
    memcpy(saved_rev, t->rev, (size_t)n), memcpy(best_rev, t->rev, (size_t)n);
    uint64_t state = seed;
    double cur = 0.0, best = 0.0;
    long done = 0;
    int kept = 0;
    for (long k = 0; k < kicks; k++) {
        if (k % 64 == 0 && now_s() > deadline) break;
        done++;
        /* A C B D from A B C D: B = p1+1..p2, C = p2+1..p3; p1 = -1 cuts at the start. */
        int p1 = -1 + below(&state, n - 2);
        int p2 = p1 + 1 + below(&state, span);
        if (p2 > n - 2) p2 = n - 2;
        int p3 = p2 + 1 + below(&state, span);
        if (p3 > n - 1) p3 = n - 1;
        const double *a = exit_pt(t, p1), *b_in = entry_pt(t, p1 + 1), *b_out = exit_pt(t, p2);
        const double *c_in = entry_pt(t, p2 + 1), *c_out = exit_pt(t, p3);
        const double *d_in = p3 + 1 < n ? entry_pt(t, p3 + 1) : NULL;
        double removed = dist(a, b_in) + dist(b_out, c_in) + (d_in ? dist(c_out, d_in) : 0.0);
        double added = dist(a, c_in) + dist(c_out, b_in) + (d_in ? dist(b_out, d_in) : 0.0);
        int seeds[6], n_seeds = 0, at[6] = {p1, p1 + 1, p2, p2 + 1, p3, p3 + 1};
        for (int m = 0; m < 6; m++) {
            if (at[m] < 0 || at[m] >= n) continue;
            int node = t->order[at[m]], dup = 0;
            for (int o = 0; o < n_seeds; o++) dup |= seeds[o] == node;
            if (!dup) seeds[n_seeds++] = node;
        }
        t->change_m = added - removed;
        t->dirty_lo = n, t->dirty_hi = -1;
        move_block(t, p2 + 1, p3 - p2, p1, 0);
        /* Without Or-3opt, the costliest move: more kicks in the same time, for about the same gain. */
        local_search(t, seeds, n_seeds, deadline, 0, s);
        int lo = t->dirty_lo, hi = t->dirty_hi;
        if (t->change_m < tolerance_m) {
            kept++;
            cur += t->change_m;
            memcpy(saved_order + lo, t->order + lo, (size_t)(hi - lo + 1) * sizeof(int));
            memcpy(saved_rev + lo, t->rev + lo, (size_t)(hi - lo + 1));
            if (cur < best - 1e-12) {
                best = cur;
                memcpy(best_order, t->order, bytes_o), memcpy(best_rev, t->rev, (size_t)n);
            }
        } else {
            memcpy(t->order + lo, saved_order + lo, (size_t)(hi - lo + 1) * sizeof(int));
            memcpy(t->rev + lo, saved_rev + lo, (size_t)(hi - lo + 1));
            refresh(t, lo, hi);
        }
    }
    memcpy(t->order, best_order, bytes_o), memcpy(t->rev, best_rev, (size_t)n);
    refresh(t, 0, n - 1);
    free(saved_order), free(best_order), free(saved_rev), free(best_rev);
    *kept_out = kept;
    return done;
}

/* ---- Python binding ---- */

typedef struct {
    Py_buffer pts, start, order, rev, near_ptr, near_idx, start_near;
} Views;

static void release(Views *v) {
    Py_buffer *all[] = {&v->pts, &v->start, &v->order, &v->rev, &v->near_ptr, &v->near_idx, &v->start_near};
    for (size_t m = 0; m < sizeof(all) / sizeof(all[0]); m++)
        if (all[m]->obj) PyBuffer_Release(all[m]);
}

/* Check sizes and indices, allocate the scratch; 0 on success (with a Python error set otherwise). */
static int setup(Tour *t, Views *v, Or3Scratch *s) {
    memset(t, 0, sizeof(*t));
    memset(s, 0, sizeof(*s));
    if (v->order.len % (Py_ssize_t)sizeof(int) != 0) {
        PyErr_SetString(PyExc_ValueError, "order must be int32");
        return -1;
    }
    int n = (int)(v->order.len / (Py_ssize_t)sizeof(int));
    if (n < 2) {
        PyErr_SetString(PyExc_ValueError, "the tour needs at least 2 nodes");
        return -1;
    }
    if (v->pts.len != (Py_ssize_t)(6 * n * sizeof(double)) || v->start.len != (Py_ssize_t)(3 * sizeof(double)) ||
        v->rev.len != n || v->near_ptr.len != (Py_ssize_t)((2 * n + 1) * sizeof(int)) ||
        v->near_idx.len % (Py_ssize_t)sizeof(int) != 0 || v->start_near.len % (Py_ssize_t)sizeof(int) != 0) {
        PyErr_SetString(PyExc_ValueError,
                        "expected pts float64 (2n, 3), start float64 (3,), order int32 (n,), rev uint8 (n,), "
                        "near_ptr int32 (2n + 1,), near_idx and start_near int32");
        return -1;
    }
    t->n = n;
    t->pts = v->pts.buf;
    memcpy(t->start, v->start.buf, sizeof(t->start));
    t->order = v->order.buf;
    t->rev = v->rev.buf;
    t->near_ptr = v->near_ptr.buf;
    t->near_idx = v->near_idx.buf;
    t->start_near = v->start_near.buf;
    t->n_start_near = (int)(v->start_near.len / (Py_ssize_t)sizeof(int));
    int n_near = (int)(v->near_idx.len / (Py_ssize_t)sizeof(int));
    if (t->near_ptr[0] != 0 || t->near_ptr[2 * n] != n_near) {
        PyErr_SetString(PyExc_ValueError, "near_ptr must run from 0 to len(near_idx)");
        return -1;
    }
    t->max_cands = t->n_start_near;
    for (int e = 0; e < 2 * n; e++) {
        int count = t->near_ptr[e + 1] - t->near_ptr[e];
        if (count < 0) {
            PyErr_SetString(PyExc_ValueError, "near_ptr must not decrease");
            return -1;
        }
        if (count > t->max_cands) t->max_cands = count;
    }
    for (int m = 0; m < n_near; m++)
        if (t->near_idx[m] < 0 || t->near_idx[m] >= 2 * n) {
            PyErr_SetString(PyExc_ValueError, "near_idx holds an endpoint id outside 0..2n-1");
            return -1;
        }
    for (int m = 0; m < t->n_start_near; m++)
        if (t->start_near[m] < 0 || t->start_near[m] >= 2 * n) {
            PyErr_SetString(PyExc_ValueError, "start_near holds an endpoint id outside 0..2n-1");
            return -1;
        }
    t->pos = malloc((size_t)n * sizeof(int));
    unsigned char *placed = calloc((size_t)n, 1);
    if (!t->pos || !placed) {
        free(placed);
        PyErr_NoMemory();
        return -1;
    }
    for (int p = 0; p < n; p++) {
        int k = t->order[p];
        if (k < 0 || k >= n || placed[k]) {
            free(placed);
            PyErr_SetString(PyExc_ValueError, "order must be a permutation of 0..n-1");
            return -1;
        }
        placed[k] = 1;
        t->pos[k] = p;
        t->rev[p] = t->rev[p] != 0;
    }
    free(placed);
    t->block_order = malloc((size_t)n * sizeof(int));
    t->block_rev = malloc((size_t)n);
    t->stamp = calloc((size_t)(2 * n), sizeof(int));
    t->queue = malloc((size_t)n * sizeof(int));
    t->queued = calloc((size_t)n, 1);
    int cap = 2 * t->max_cands + 1;
    s->starts = malloc((size_t)cap * sizeof(Cand));
    s->ends = malloc((size_t)cap * sizeof(Cand));
    s->seen = malloc((size_t)cap * sizeof(int));
    if (!t->block_order || !t->block_rev || !t->stamp || !t->queue || !t->queued || !s->starts || !s->ends || !s->seen) {
        PyErr_NoMemory();
        return -1;
    }
    return 0;
}

static void teardown(Tour *t, Or3Scratch *s) {
    free(t->pos), free(t->block_order), free(t->block_rev), free(t->stamp), free(t->queue), free(t->queued);
    free(s->starts), free(s->ends), free(s->seen);
}

#define VIEW_FORMAT "y*y*w*w*y*y*y*"
#define VIEW_ARGS(v) &(v).pts, &(v).start, &(v).order, &(v).rev, &(v).near_ptr, &(v).near_idx, &(v).start_near

static PyObject *py_local_search(PyObject *self, PyObject *args) {
    Views v = {0};
    Py_buffer seeds = {0};
    double budget_s;
    int or3;
    if (!PyArg_ParseTuple(args, VIEW_FORMAT "y*dp", VIEW_ARGS(v), &seeds, &budget_s, &or3)) {
        release(&v);
        return NULL;
    }
    Tour t;
    Or3Scratch s;
    PyObject *result = NULL;
    if (setup(&t, &v, &s) == 0) {
        int n_seeds = (int)(seeds.len / (Py_ssize_t)sizeof(int)), ok = seeds.len % (Py_ssize_t)sizeof(int) == 0;
        const int *seed_nodes = seeds.buf;
        for (int m = 0; ok && m < n_seeds; m++) ok = seed_nodes[m] >= 0 && seed_nodes[m] < t.n;
        if (!ok) {
            PyErr_SetString(PyExc_ValueError, "seeds must be int32 node indices");
        } else {
            int moved;
            double deadline = now_s() + budget_s;
            Py_BEGIN_ALLOW_THREADS;
            moved = local_search(&t, seed_nodes, n_seeds, deadline, or3, &s);
            Py_END_ALLOW_THREADS;
            result = Py_BuildValue("(Od)", moved ? Py_True : Py_False, t.change_m);
        }
    }
    teardown(&t, &s);
    PyBuffer_Release(&seeds);
    release(&v);
    return result;
}

static PyObject *py_kick_search(PyObject *self, PyObject *args) {
    Views v = {0};
    long kicks;
    unsigned long long seed;
    double tolerance_m, budget_s;
    int span;
    if (!PyArg_ParseTuple(args, VIEW_FORMAT "lKdid", VIEW_ARGS(v), &kicks, &seed, &tolerance_m, &span, &budget_s)) {
        release(&v);
        return NULL;
    }
    Tour t;
    Or3Scratch s;
    PyObject *result = NULL;
    if (setup(&t, &v, &s) == 0) {
        if (span < 1) {
            PyErr_SetString(PyExc_ValueError, "span must be at least 1");
        } else if (t.n < 4) {
            result = Py_BuildValue("(ll)", 0L, 0L);
        } else {
            long done;
            int kept = 0;
            double deadline = now_s() + budget_s;
            Py_BEGIN_ALLOW_THREADS;
            done = kick_search(&t, kicks, (uint64_t)seed, tolerance_m, span, deadline, &s, &kept);
            Py_END_ALLOW_THREADS;
            if (done < 0)
                PyErr_NoMemory();
            else
                result = Py_BuildValue("(ll)", done, (long)kept);
        }
    }
    teardown(&t, &s);
    release(&v);
    return result;
}

static PyMethodDef methods[] = {
    {"local_search", py_local_search, METH_VARARGS,
     "local_search(pts, start, order, rev, near_ptr, near_idx, start_near, seeds, budget_s, or3) -> (moved, change_m)\n\n"
     "2-opt, Or-opt and (if or3) Or-3opt from the seed nodes until no move helps; order and rev change in place."},
    {"kick_search", py_kick_search, METH_VARARGS,
     "kick_search(pts, start, order, rev, near_ptr, near_idx, start_near, kicks, seed, tolerance_m, span, budget_s)"
     " -> (kicks_done, kicks_kept)\n\n"
     "Iterated local search with local double bridges; order and rev end on the shortest path seen."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_tour_search",
    .m_doc = "The order's compiled local search (planner.tour_search wraps it).",
    .m_size = -1,
    .m_methods = methods,
};

PyMODINIT_FUNC PyInit__tour_search(void) { return PyModule_Create(&module); }
