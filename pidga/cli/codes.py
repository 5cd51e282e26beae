"""The command's exit codes beyond 0 (success), 1 (``pidga verify``'s and ``pidga analyze``'s
FAIL) and 2 (a user mistake)."""

#: A run in which nothing stayed stable (the tuned gains diverged, or the simulated ones did).
NOTHING_STABLE = 3
#: ``pidga tune``: the tuned gains are unstable (a pole outside the unit circle), or their
#: oscillation does not die out over a longer horizon (the results are written, and say why).
NOT_SHIPPABLE = 4
