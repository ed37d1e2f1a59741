/* Counts calls to malloc: preloaded by bench_allocations.py (LD_PRELOAD),
 * read through ctypes (malloc_count). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stddef.h>

static void* (*next_malloc)(size_t) = NULL;
static long calls = 0;

long malloc_count(void) { return calls; }

void* malloc(size_t size) {
  if (next_malloc == NULL) next_malloc = (void* (*)(size_t))dlsym(RTLD_NEXT, "malloc");
  ++calls;
  return next_malloc(size);
}
