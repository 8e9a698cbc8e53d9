/* Recoverable MuJoCo engine errors.
 *
 * MuJoCo's mju_error must not return to its caller (the engine code after it
 * goes on as if the call had not happened, e.g. mj_stackAlloc hands out memory
 * past the stack), and unwinding a Rust panic through MuJoCo's C frames is
 * undefined behaviour. MuJoCo's own Python bindings longjmp out of the handler
 * to a setjmp taken just outside the engine call; this file does the same in
 * C, so that only MuJoCo's C frames lie between the setjmp and the longjmp and
 * no Rust frame is ever skipped. The caller then resets the mjData (its stack
 * pointer and arrays are left wherever the error found them).
 *
 * An error outside a guarded call (e.g. while rendering) goes to the fallback
 * handler that Rust installs, which aborts with a clear message. */
#include <setjmp.h>
#include <stdlib.h>
#include <string.h>
#include <mujoco/mujoco.h>

typedef struct guard {
  jmp_buf env;
  char* msg;
  int cap;
} guard;

/* One per thread: environments on worker threads fail independently. */
static _Thread_local guard* current = NULL;
static void (*fallback)(const char*) = NULL;

static void copy_message(guard* g, const char* msg) {
  if (g->msg == NULL || g->cap <= 0) return;
  strncpy(g->msg, msg ? msg : "unknown MuJoCo error", (size_t)g->cap - 1);
  g->msg[g->cap - 1] = '\0';
}

static void on_error(const char* msg) {
  guard* g = current;
  if (g != NULL) {
    copy_message(g, msg);
    longjmp(g->env, 1);
  }
  if (fallback != NULL) fallback(msg);
  abort();
}

void blimpsim_install_error_handler(void (*fallback_handler)(const char*)) {
  fallback = fallback_handler;
  mju_user_error = on_error;
}

/* Runs fn(m, d); returns 0, or 1 with MuJoCo's message in msg after an
 * engine error. */
int blimpsim_guarded(void (*fn)(const mjModel*, mjData*), const mjModel* m, mjData* d, char* msg, int cap) {
  guard g;
  guard* volatile previous = current;
  g.msg = msg;
  g.cap = cap;
  if (setjmp(g.env) != 0) {
    current = previous;
    return 1;
  }
  current = &g;
  fn(m, d);
  current = previous;
  return 0;
}

/* mj_makeData under the guard (it calls mju_error when allocation fails). */
mjData* blimpsim_guarded_make_data(const mjModel* m, char* msg, int cap) {
  guard g;
  guard* volatile previous = current;
  mjData* volatile d = NULL;
  g.msg = msg;
  g.cap = cap;
  if (setjmp(g.env) != 0) {
    current = previous;
    return NULL;
  }
  current = &g;
  d = mj_makeData(m);
  current = previous;
  return d;
}
