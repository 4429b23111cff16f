// Error shim for MuJoCo 2.2.2.
//
// MuJoCo reports fatal errors through mju_error(), whose default handler writes MUJOCO_LOG.TXT
// into the working directory and calls exit(). A handler that simply returns is no better:
// MuJoCo carries on after mju_error() with corrupt state. So every call that can fail runs inside
// a guard: the guard setjmp()s, installs xval_error_handler as MuJoCo's thread-local error
// handler, and the handler copies the message and longjmp()s back to the guard, which returns 1.
//
// A longjmp must never cross Rust frames (that is undefined behaviour). MuJoCo calls the
// mjcb_control / mjcb_passive callbacks from inside mj_step, and those are Rust; therefore the
// Rust callbacks must not call any MuJoCo function that can raise mju_error().

#include <pthread.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

// Exported by libmujoco.so 2.2.2, not declared in its headers.
typedef void (*xval_msg_fn)(const char*);
xval_msg_fn _mjPRIVATE__get_tls_error_fn(void);
void _mjPRIVATE__set_tls_error_fn(xval_msg_fn h);
xval_msg_fn _mjPRIVATE__get_tls_warning_fn(void);
void _mjPRIVATE__set_tls_warning_fn(xval_msg_fn h);

#define XVAL_MSG 1024

static _Thread_local jmp_buf* tls_guard = NULL;
static _Thread_local char tls_error[XVAL_MSG];
static _Thread_local char tls_warning[XVAL_MSG];
static _Thread_local unsigned long tls_warning_seq = 0;

static void copy_msg(char* dst, int dstsz, const char* src) {
  if (!dst || dstsz <= 0) return;
  if (!src) src = "";
  strncpy(dst, src, (size_t)dstsz - 1);
  dst[dstsz - 1] = 0;
}

// Error handler: jump back to this thread's guard. Without a guard it must not return into
// MuJoCo, so it reports on stderr and aborts (never exit(), never the log file).
void xval_error_handler(const char* msg) {
  copy_msg(tls_error, XVAL_MSG, msg);
  if (tls_guard) longjmp(*tls_guard, 1);
  fprintf(stderr, "MuJoCo error outside a guarded call (aborting): %s\n", tls_error);
  fflush(stderr);
  abort();
}

// Warning handler: remember the text; MuJoCo's default would append to MUJOCO_LOG.TXT.
void xval_warning_handler(const char* msg) {
  copy_msg(tls_warning, XVAL_MSG, msg);
  tls_warning_seq++;
}

static pthread_once_t install_once = PTHREAD_ONCE_INIT;
static void install(void) {
  mju_user_error = xval_error_handler;
  mju_user_warning = xval_warning_handler;
}

// Install the process-global handlers (idempotent, thread-safe). Every wrapper calls it.
void xval_init(void) { pthread_once(&install_once, install); }

unsigned long xval_warning_seq(void) { return tls_warning_seq; }

void xval_last_warning(char* buf, int bufsz) { copy_msg(buf, bufsz, tls_warning); }

// This thread's MuJoCo handlers are ours from its first guarded call on, and stay: outside a
// guard they do what MuJoCo's defaults would (the error handler aborts with the message), and
// setting them once spares libmujoco's TLS accessors (__tls_get_addr) four calls per step.
static _Thread_local int tls_installed = 0;

// Run fn(ctx) with MuJoCo errors trapped. Results travel through *ctx (memory, so they survive
// the longjmp). Guards nest: the previous guard is restored on the way out.
static int guarded(void (*fn)(void*), void* ctx, char* err, int errsz) {
  xval_init();
  if (!tls_installed) {
    _mjPRIVATE__set_tls_error_fn(xval_error_handler);
    _mjPRIVATE__set_tls_warning_fn(xval_warning_handler);
    tls_installed = 1;
  }
  jmp_buf env;
  jmp_buf* prev_guard = tls_guard;
  int failed = 0;
  if (setjmp(env) == 0) {
    tls_guard = &env;
    fn(ctx);
  } else {
    failed = 1;
  }
  tls_guard = prev_guard;
  if (failed) copy_msg(err, errsz, tls_error);
  return failed;
}

// ---- wrappers: 0 on success, 1 with the message in err -----------------------------------

typedef struct {
  const char* file;
  mjModel* m;
  char msg[XVAL_MSG];
} load_ctx;

static void do_load(void* p) {
  load_ctx* c = (load_ctx*)p;
  c->m = mj_loadXML(c->file, NULL, c->msg, XVAL_MSG);
}

// mj_loadXML returns NULL and fills its own buffer for parse/compile errors; it may also raise
// mju_error. Both come back as 1 with the message.
int xval_load_xml(const char* file, mjModel** out, char* err, int errsz) {
  load_ctx c;
  c.file = file;
  c.m = NULL;
  c.msg[0] = 0;
  *out = NULL;
  if (guarded(do_load, &c, err, errsz)) return 1;
  if (!c.m) {
    copy_msg(err, errsz, c.msg[0] ? c.msg : "mj_loadXML failed without a message");
    return 1;
  }
  *out = c.m;
  return 0;
}

typedef struct {
  const mjModel* m;
  mjData* d;
} md_ctx;

static void do_make_data(void* p) {
  md_ctx* c = (md_ctx*)p;
  c->d = mj_makeData(c->m);
}

int xval_make_data(const mjModel* m, mjData** out, char* err, int errsz) {
  md_ctx c = {m, NULL};
  *out = NULL;
  int rc = guarded(do_make_data, &c, err, errsz);
  if (rc) {
    if (c.d) mj_deleteData(c.d);
    return 1;
  }
  if (!c.d) {
    copy_msg(err, errsz, "mj_makeData returned NULL");
    return 1;
  }
  *out = c.d;
  return 0;
}

static void do_step(void* p) { md_ctx* c = (md_ctx*)p; mj_step(c->m, c->d); }
static void do_forward(void* p) { md_ctx* c = (md_ctx*)p; mj_forward(c->m, c->d); }
static void do_reset(void* p) { md_ctx* c = (md_ctx*)p; mj_resetData(c->m, c->d); }

int xval_step(const mjModel* m, mjData* d, char* err, int errsz) {
  md_ctx c = {m, d};
  return guarded(do_step, &c, err, errsz);
}

typedef struct {
  const mjModel* m;
  mjData* d;
  unsigned long long n;
} step_n_ctx;

static void do_step_n(void* p) {
  step_n_ctx* c = (step_n_ctx*)p;
  for (unsigned long long i = 0; i < c->n; i++) mj_step(c->m, c->d);
}

// n plain mj_step calls under one guard: the engine's own stepping cost, for the benchmark.
int xval_step_n(const mjModel* m, mjData* d, unsigned long long n, char* err, int errsz) {
  step_n_ctx c = {m, d, n};
  return guarded(do_step_n, &c, err, errsz);
}

int xval_forward(const mjModel* m, mjData* d, char* err, int errsz) {
  md_ctx c = {m, d};
  return guarded(do_forward, &c, err, errsz);
}

int xval_reset_data(const mjModel* m, mjData* d, char* err, int errsz) {
  md_ctx c = {m, d};
  return guarded(do_reset, &c, err, errsz);
}

typedef struct {
  mjModel* m;
  mjData* d;
} const_ctx;

static void do_set_const(void* p) {
  const_ctx* c = (const_ctx*)p;
  c->d = mj_makeData(c->m);
  mj_setConst(c->m, c->d);
}

// mj_setConst with a scratch mjData (freed even if MuJoCo errors).
int xval_set_const(mjModel* m, char* err, int errsz) {
  const_ctx c = {m, NULL};
  int rc = guarded(do_set_const, &c, err, errsz);
  if (c.d) mj_deleteData(c.d);
  return rc;
}

typedef struct {
  const mjModel* m;
  mjData* d;
  mjtNum eps;
  mjtByte centered;
  mjtNum *A, *B, *C, *D;
} fd_ctx;

static void do_transition_fd(void* p) {
  fd_ctx* c = (fd_ctx*)p;
  mjd_transitionFD(c->m, c->d, c->eps, c->centered, c->A, c->B, c->C, c->D);
}

int xval_transition_fd(const mjModel* m, mjData* d, mjtNum eps, int centered, mjtNum* A,
                       mjtNum* B, mjtNum* C, mjtNum* D, char* err, int errsz) {
  fd_ctx c = {m, d, eps, (mjtByte)(centered ? 1 : 0), A, B, C, D};
  return guarded(do_transition_fd, &c, err, errsz);
}

static void do_force_error(void* p) {
  (void)p;
  mju_error("forced error for tests");
}

// Raise mju_error inside a guard (tests the trap end to end).
int xval_force_error(char* err, int errsz) { return guarded(do_force_error, NULL, err, errsz); }
