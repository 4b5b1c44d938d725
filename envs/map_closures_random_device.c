/* A fixed std::random_device for the MapClosures engine (issue 34; qcsa.admission.map_closures, "Determinism").
 *
 * MapClosures' 2D RANSAC (map_closures::RansacAlignment2D) seeds a fresh std::mt19937 from std::random_device{}()
 * on every trial, so two runs on the same local maps could give other closure poses and inlier counts. Its Python
 * extension imports libstdc++'s std::random_device::_M_getval() dynamically (`nm -D`: U
 * _ZNSt13random_device9_M_getvalEv@GLIBCXX_3.4.18); std::random_device::operator() is that call inlined. This
 * library, preloaded into the worker's process only (LD_PRELOAD, set by qcsa.admission.map_closures.run_map_closures),
 * defines the symbol first, so every draw is the next value of a fixed sequence: SplitMix64 over a counter that
 * starts at 0 when the worker starts. The worker adds its local maps in order in one thread (OPENCV_FOR_THREADS_NUM=1),
 * so the n-th draw is the same on every run, and so are the closures. An object without symbol versions satisfies a
 * versioned reference (glibc's loader accepts it), so no version script is needed.
 *
 * qcsa_random_device_draws() says how many values were drawn (the worker reports it: zero draws with closure
 * candidates means the shim was not the one called). tools/setup.sh builds it into <venv>-map-closures/lib/.
 */
#include <stdint.h>

static uint64_t draws;

/* std::random_device::_M_getval(): `this` is ignored, the random_device's own source is never read. */
unsigned int _ZNSt13random_device9_M_getvalEv(void *self) {
    (void)self;
    uint64_t z = (draws++ + 1) * UINT64_C(0x9e3779b97f4a7c15);
    z = (z ^ (z >> 30)) * UINT64_C(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94d049bb133111eb);
    z ^= z >> 31;
    return (unsigned int)(z >> 32);
}

uint64_t qcsa_random_device_draws(void) { return draws; }
