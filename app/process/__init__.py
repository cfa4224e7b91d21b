"""What every process of the product shares: how it starts, stops and dies with its parent.

Modules:
    interrupt: Ctrl-C that is never lost, even when library code swallows the interrupt.
    parent_death: a child process dies with its parent (the kernel kills it).
    realtime: real-time scheduling for the processes the arm's safety depends on.
    threads: the product's background threads, started and stopped one way.
    startup: the first half second of ``serve``: start-up work kept off the way to serving.
    warm_up: a worker's IK kernels loaded and its heap frozen before the first task.
    worker_life: a worker ends on SIGTERM by unwinding, and its memory is capped.
"""
