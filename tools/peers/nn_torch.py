"""Peer timing for benches/nn.rs: the same 4-64-64-2 network and DQN training step in PyTorch.

Single-threaded (OMP_NUM_THREADS=1 and torch.set_num_threads(1)) to compare with one Rust
thread. Prints the median of repeated timings in microseconds.

    OMP_NUM_THREADS=1 tools/.venv/bin/python tools/peers/nn_torch.py
"""

import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch  # noqa: E402
import torch.nn as nn  # noqa: E402
from record import record  # noqa: E402

torch.set_num_threads(1)
torch.manual_seed(0)


class DQN(nn.Module):
    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(4, 64)
        self.fc2 = nn.Linear(64, 64)
        self.out = nn.Linear(64, 2)

    def forward(self, x):
        x = torch.relu(self.fc1(x))
        x = torch.relu(self.fc2(x))
        return self.out(x)


def timeit(fn, repeats=30, inner=200):
    for _ in range(inner):
        fn()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter() - t0) / inner * 1e6)
    return statistics.median(samples)


policy, target = DQN(), DQN()
target.load_state_dict(policy.state_dict())
opt = torch.optim.Adam(policy.parameters(), lr=1e-3)
crit = nn.MSELoss()

x1 = torch.rand(1, 4) - 0.5
x64 = torch.rand(64, 4) - 0.5
states = torch.rand(64, 4) - 0.5
next_states = torch.rand(64, 4) - 0.5
actions = torch.randint(0, 2, (64, 1))
rewards = torch.ones(64)
dones = torch.zeros(64)


def fwd1():
    with torch.no_grad():
        policy(x1)


def fwd64():
    with torch.no_grad():
        policy(x64)


def step():
    # The chapter's update, verbatim apart from the sampling.
    q_values = policy(states).gather(1, actions).squeeze()
    with torch.no_grad():
        next_q = target(next_states).max(1)[0]
    targets = rewards + 0.99 * next_q * (1 - dones)
    loss = crit(q_values, targets)
    opt.zero_grad()
    loss.backward()
    opt.step()


f1, f64, st = timeit(fwd1), timeit(fwd64), timeit(step, inner=100)
print(f"torch {torch.__version__}, threads {torch.get_num_threads()}")
print(f"forward batch 1:   {f1:8.2f} us")
print(f"forward batch 64:  {f64:8.2f} us")
print(f"dqn train step 64: {st:8.2f} us")
record(
    "nn",
    [
        ("nn_forward_4_64_64_2/batch_1", f1 * 1e-6, "forward pass, batch 1"),
        ("nn_forward_4_64_64_2/batch_64", f64 * 1e-6, "forward pass, batch 64"),
        ("dqn_train_step_4_64_64_2/batch_64_adam", st * 1e-6, "the chapter's DQN update, batch 64"),
    ],
)
