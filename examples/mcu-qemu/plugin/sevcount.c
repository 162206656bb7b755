/*
 * sevcount: a minimal QEMU TCG plugin that counts executed guest instructions exactly
 * and reports the count between consecutive pairs of Thumb `SEV` instructions (0xbf40).
 *
 * The firmware brackets each measured interval with two SEVs; for the k-th pair the
 * plugin writes one line "<instructions from the first SEV up to, not including, the
 * second>" (so an empty pair, SEV immediately followed by SEV, reads 1).
 *
 * Debian's QEMU 7.2 is built with plugin support but ships no <qemu-plugin.h>, so the
 * few API declarations used here are written out below (QEMU 7.2, plugin API version 1;
 * from 9.0 on, qemu_plugin_insn_data has a different signature and this file would need
 * the real header).
 *
 * Pausing: a Thumb `YIELD` (0xbf10) inside an interval pauses the count, the next
 * `YIELD` resumes it. Each line is then "<counted> <paused>": the instructions of the
 * interval outside and inside the paused stretches (the second column is 0 for a
 * firmware that never executes YIELD; the first column is unchanged by this feature).
 * The board-loop firmware pauses around the emulated servos' work.
 *
 * Arguments (-plugin ./libsevcount.so,out=FILE[,hist=FILE]):
 *   out=FILE   where to write the per-interval counts (default: QEMU's plugin log).
 *   hist=FILE  also write "<address, decimal> <executions>" for every instruction executed inside
 *              measured intervals (a flat profile; much slower: one callback per insn).
 *
 * Build: gcc -shared -fPIC -O2 -fvisibility=hidden -o libsevcount.so sevcount.c
 */
#include <inttypes.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- The subset of QEMU 7.2's include/qemu/qemu-plugin.h used here ---------------- */
#define QEMU_PLUGIN_EXPORT __attribute__((visibility("default")))
#define QEMU_PLUGIN_VERSION 1

typedef uint64_t qemu_plugin_id_t;
typedef struct qemu_info_t qemu_info_t; /* only passed through: kept opaque */
struct qemu_plugin_tb;
struct qemu_plugin_insn;

enum qemu_plugin_cb_flags {
    QEMU_PLUGIN_CB_NO_REGS,
    QEMU_PLUGIN_CB_R_REGS,
    QEMU_PLUGIN_CB_RW_REGS,
};

enum qemu_plugin_op {
    QEMU_PLUGIN_INLINE_ADD_U64,
};

typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id,
                                               struct qemu_plugin_tb *tb);
typedef void (*qemu_plugin_vcpu_udata_cb_t)(unsigned int vcpu_index, void *userdata);
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void *userdata);

void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id,
                                           qemu_plugin_vcpu_tb_trans_cb_t cb);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
struct qemu_plugin_insn *qemu_plugin_tb_get_insn(const struct qemu_plugin_tb *tb,
                                                 size_t idx);
const void *qemu_plugin_insn_data(const struct qemu_plugin_insn *insn);
size_t qemu_plugin_insn_size(const struct qemu_plugin_insn *insn);
uint64_t qemu_plugin_insn_vaddr(const struct qemu_plugin_insn *insn);
void qemu_plugin_register_vcpu_insn_exec_inline(struct qemu_plugin_insn *insn,
                                                enum qemu_plugin_op op, void *ptr,
                                                uint64_t imm);
void qemu_plugin_register_vcpu_insn_exec_cb(struct qemu_plugin_insn *insn,
                                            qemu_plugin_vcpu_udata_cb_t cb,
                                            enum qemu_plugin_cb_flags flags,
                                            void *userdata);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb,
                                    void *userdata);
void qemu_plugin_outs(const char *string);

QEMU_PLUGIN_EXPORT int qemu_plugin_version = QEMU_PLUGIN_VERSION;
QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info,
                                           int argc, char **argv);
/* ------------------------------------------------------------------------------------ */

/* Single vCPU (mps2-an386 has one core), so plain globals suffice. */
static uint64_t insn_count;      /* every executed instruction (inline add) */
static uint64_t interval_start;  /* insn_count at the first SEV of the open pair */
static bool in_interval;
static uint64_t markers;
static bool paused;              /* between a pausing YIELD and the resuming one */
static uint64_t pause_start;     /* insn_count at the pausing YIELD */
static uint64_t paused_total;    /* every paused instruction so far */
static uint64_t paused_at_open;  /* paused_total at the first SEV of the open pair */

static FILE *out;
static char *out_path;

/* Flat profile: executions per halfword address, only inside intervals. */
#define HIST_LIMIT (4u << 20) /* code SSRAM: 4 MiB at 0x0 */
static uint64_t *hist;
static char *hist_path;

static void on_sev(unsigned int vcpu, void *udata)
{
    (void)vcpu;
    (void)udata;
    /* The inline add of this SEV is emitted before this callback, so insn_count
     * already includes it: for the pair, count [first SEV, second SEV). */
    markers++;
    if (!in_interval) {
        interval_start = insn_count;
        paused_at_open = paused_total;
        in_interval = true;
    } else {
        uint64_t p = paused_total - paused_at_open;
        fprintf(out, "%" PRIu64 " %" PRIu64 "\n", insn_count - interval_start - p, p);
        in_interval = false;
    }
}

static void on_yield(unsigned int vcpu, void *udata)
{
    (void)vcpu;
    (void)udata;
    /* insn_count includes this YIELD: the pausing one is counted, the resuming one
     * is not. */
    if (!paused) {
        pause_start = insn_count;
        paused = true;
    } else {
        paused_total += insn_count - pause_start;
        paused = false;
    }
}

static void on_insn_hist(unsigned int vcpu, void *udata)
{
    (void)vcpu;
    if (in_interval) {
        hist[(uintptr_t)udata >> 1]++;
    }
}

static void tb_trans(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    (void)id;
    size_t n = qemu_plugin_tb_n_insns(tb);
    for (size_t i = 0; i < n; i++) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64,
                                                   &insn_count, 1);
        if (qemu_plugin_insn_size(insn) == 2) {
            uint16_t op;
            memcpy(&op, qemu_plugin_insn_data(insn), 2);
            if (op == 0xbf40) { /* SEV (T1) */
                qemu_plugin_register_vcpu_insn_exec_cb(insn, on_sev,
                                                       QEMU_PLUGIN_CB_NO_REGS, NULL);
            } else if (op == 0xbf10) { /* YIELD (T1) */
                qemu_plugin_register_vcpu_insn_exec_cb(insn, on_yield,
                                                       QEMU_PLUGIN_CB_NO_REGS, NULL);
            }
        }
        if (hist) {
            uint64_t va = qemu_plugin_insn_vaddr(insn);
            if (va < HIST_LIMIT) {
                qemu_plugin_register_vcpu_insn_exec_cb(insn, on_insn_hist,
                                                       QEMU_PLUGIN_CB_NO_REGS,
                                                       (void *)(uintptr_t)va);
            }
        }
    }
}

static void at_exit(qemu_plugin_id_t id, void *udata)
{
    (void)id;
    (void)udata;
    char line[160];
    snprintf(line, sizeof line,
             "sevcount: %" PRIu64 " instructions, %" PRIu64 " markers%s\n", insn_count,
             markers, in_interval ? " (odd: last interval left open)" : "");
    qemu_plugin_outs(line);
    fflush(out);
    if (out != stderr) {
        fclose(out);
    }
    if (hist) {
        FILE *h = fopen(hist_path, "w");
        if (h) {
            for (uint64_t i = 0; i < HIST_LIMIT / 2; i++) {
                if (hist[i]) {
                    fprintf(h, "%" PRIu64 " %" PRIu64 "\n", i << 1, hist[i]);
                }
            }
            fclose(h);
        }
    }
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info,
                                           int argc, char **argv)
{
    (void)info;
    for (int i = 0; i < argc; i++) {
        if (strncmp(argv[i], "out=", 4) == 0) {
            out_path = argv[i] + 4;
        } else if (strncmp(argv[i], "hist=", 5) == 0) {
            hist_path = argv[i] + 5;
        } else {
            fprintf(stderr, "sevcount: unknown argument '%s'\n", argv[i]);
            return -1;
        }
    }
    out = out_path ? fopen(out_path, "w") : stderr;
    if (!out) {
        fprintf(stderr, "sevcount: cannot open '%s'\n", out_path);
        return -1;
    }
    if (hist_path) {
        hist = calloc(HIST_LIMIT / 2, sizeof *hist);
        if (!hist) {
            return -1;
        }
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, tb_trans);
    qemu_plugin_register_atexit_cb(id, at_exit, NULL);
    return 0;
}
