/* The machine's floor for a 1 kHz loop's on-time figure, without Python: absolute deadlines
 * (clock_nanosleep TIMER_ABSTIME on CLOCK_MONOTONIC), optional SCHED_FIFO, optional busy work
 * per period. A period between successive wake-ups > 1.5 T is a late tick, as in
 * grasp_control.timing.LoopStats. Built and run by benchmarks/bench_tree_nodes.py.
 * usage: pacing_floor SECONDS WORK_SECONDS PRIORITY    prints: ticks missed               */
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc != 4) { fprintf(stderr, "usage: %s SECONDS WORK_SECONDS PRIORITY\n", argv[0]); return 2; }
    double seconds = atof(argv[1]), work = atof(argv[2]), period = 1e-3;
    int prio = atoi(argv[3]);
    if (prio > 0) {
        struct sched_param sp = {.sched_priority = prio};
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) { perror("sched_setscheduler"); return 2; }
    }
    struct timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    double start = now(), last = -1.0;
    long ticks = 0, missed = 0;
    while (now() - start < seconds) {
        next.tv_nsec += 1000000L;
        if (next.tv_nsec >= 1000000000L) { next.tv_nsec -= 1000000000L; next.tv_sec += 1; }
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
        double woke = now();
        if (last >= 0.0 && woke - last > 1.5 * period) missed++;
        last = woke;
        ticks++;
        while (now() < woke + work) { }
    }
    printf("%ld %ld\n", ticks, missed);
    return 0;
}
