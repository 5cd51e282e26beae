"""The command's exit codes beyond 0 (success), 1 (``pidga verify``'s FAIL) and 2 (a user mistake)."""

#: A run in which nothing stayed stable (the tuned gains diverged, or the simulated ones did).
NOTHING_STABLE = 3
