// MuJoCo's warnings, kept in C.
//
// mjauv installs mjauv_warning_sink as MuJoCo's mju_user_warning while MuJoCo runs (the
// physics steps, the compile of a world) and reads the messages afterwards.  A Python
// function as the handler would run Python inside MuJoCo's C code: an exception raised
// there (a Ctrl-C's KeyboardInterrupt, pending when the handler starts) cannot unwind
// through C, and the process aborts ("libc++abi: terminating").
//
// The messages are per thread: MuJoCo warns in the thread that called it, so simulations
// stepped in parallel threads keep their warnings apart.

#include <string.h>

#define SINK_SIZE 32      // messages kept between two reads; later ones are counted
#define SINK_LENGTH 512   // characters kept of each message

static _Thread_local char sink[SINK_SIZE][SINK_LENGTH];
static _Thread_local int sink_count;
static _Thread_local int sink_lost;

// The handler: keeps the message (cut to SINK_LENGTH - 1 characters).
void mjauv_warning_sink(const char* message) {
  if (sink_count >= SINK_SIZE) {
    sink_lost++;
    return;
  }
  strncpy(sink[sink_count], message ? message : "", SINK_LENGTH - 1);
  sink[sink_count][SINK_LENGTH - 1] = '\0';
  sink_count++;
}

// Messages kept since the last clear (at most SINK_SIZE).
int mjauv_warnings_pending(void) { return sink_count; }

// Messages that came when SINK_SIZE were already kept.
int mjauv_warnings_lost(void) { return sink_lost; }

// The i-th kept message, or "" when there is none.
const char* mjauv_warning(int i) { return (i >= 0 && i < sink_count) ? sink[i] : ""; }

void mjauv_warnings_clear(void) {
  sink_count = 0;
  sink_lost = 0;
}
