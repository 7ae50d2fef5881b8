"""13.6.2 has no code in the chapter: the same TD(0) / constant-alpha MC comparison on the
5-state random walk as rlbook's (one run: 100 episodes, 7 methods), in plain NumPy, timed."""
import sys, time, json
from record import record
import numpy as np

runs = int(sys.argv[1]) if len(sys.argv) > 1 else 100
truth = np.arange(1, 6) / 6.0
t0 = time.perf_counter()
for _ in range(runs):
    eps = []
    for _ in range(100):
        s, states = 3, [3]
        while s not in (0, 6):
            s += 1 if np.random.rand() < 0.5 else -1
            states.append(s)
        eps.append((states, 1.0 if s == 6 else 0.0))
    for kind, alpha in [("td", 0.05), ("td", 0.1), ("td", 0.15), ("mc", 0.01), ("mc", 0.02), ("mc", 0.03), ("mc", 0.04)]:
        V = np.full(7, 0.5); V[0] = V[6] = 0.0
        errs = []
        for states, R in eps:
            if kind == "td":
                for t in range(len(states) - 1):
                    r = R if t + 2 == len(states) else 0.0
                    V[states[t]] += alpha * (r + V[states[t + 1]] - V[states[t]])
            else:
                for st in states[:-1]:
                    V[st] += alpha * (R - V[st])
            errs.append(np.sqrt(np.mean((V[1:6] - truth) ** 2)))
seconds = time.perf_counter() - t0
print(json.dumps({"section": "13.6.2", "runs": runs, "seconds": seconds}))
record("13.6.2", [("random_walk_td0_mc_100_episodes_7_methods", seconds / runs, "one run: 100 episodes x 7 methods")])
