"""Peer timing for 13.7.2: the chapter's DQN loop on CartPole-v1 (gymnasium==1.2.3, PyTorch),
without rendering, for a fixed number of episodes, single-threaded.

The loop is the chapter's (it ignores `truncated`), with one addition: episodes are cut at
CAP steps, as in rlbook's `faithful` variant, so a run that balances the pole still ends.
Prints wall time, environment steps, and the time per episode and per step.

    OMP_NUM_THREADS=1 tools/.venv/bin/python tools/peers/dqn_torch.py [episodes] [seed] [steps]

With `steps`, the run stops after that many environment steps in all (the last episode cut
where the count is reached) and records nothing: the side-by-side DQN workload
(tools/peers/workload.py 13.7.2), timed per step against rlbook's `dqn_loop::train_steps`.
"""

import os
import random
import sys
import time
from collections import deque

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.nn as nn  # noqa: E402
import torch.optim as optim  # noqa: E402
from record import record  # noqa: E402

torch.set_num_threads(1)
episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 100
seed = int(sys.argv[2]) if len(sys.argv) > 2 else 0
budget = int(sys.argv[3]) if len(sys.argv) > 3 else None
CAP = 10_000
random.seed(seed)
np.random.seed(seed)
torch.manual_seed(seed)

env = gym.make("CartPole-v1")
env.reset(seed=seed)
env.action_space.seed(seed)
gamma, eps, eps_end, eps_decay = 0.99, 1.0, 0.01, 0.995
batch_size, lr, target_update, buffer_size = 64, 1e-3, 10, 10_000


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


replay = deque(maxlen=buffer_size)
policy, target = DQN(), DQN()
target.load_state_dict(policy.state_dict())
opt = optim.Adam(policy.parameters(), lr=lr)
crit = nn.MSELoss()


def select_action(state, epsilon):
    if random.random() < epsilon:
        return env.action_space.sample()
    with torch.no_grad():
        return policy(torch.FloatTensor(state).unsqueeze(0)).argmax().item()


steps, returns, capped = 0, [], 0
t0 = time.perf_counter()
for episode in range(episodes):
    if budget is not None and steps >= budget:
        break
    state, _ = env.reset()
    total, done, length = 0.0, False, 0
    while not done and length < CAP and (budget is None or steps + length < budget):
        action = select_action(state, eps)
        next_state, reward, done, _, _ = env.step(action)
        total += reward
        length += 1
        replay.append((state, action, reward, next_state, done))
        state = next_state
        if len(replay) > batch_size:
            batch = random.sample(replay, batch_size)
            s, a, r, s2, d = zip(*batch)
            s = torch.FloatTensor(np.array(s))
            a = torch.LongTensor(a).unsqueeze(1)
            r = torch.FloatTensor(r)
            s2 = torch.FloatTensor(np.array(s2))
            d = torch.FloatTensor(d)
            q = policy(s).gather(1, a).squeeze()
            with torch.no_grad():
                nq = target(s2).max(1)[0]
            y = r + gamma * nq * (1 - d)
            loss = crit(q, y)
            opt.zero_grad()
            loss.backward()
            opt.step()
    capped += length >= CAP
    steps += length
    returns.append(total)
    eps = max(eps_end, eps * eps_decay)
    if episode % target_update == 0:
        target.load_state_dict(policy.state_dict())
wall = time.perf_counter() - t0
ran = len(returns)
print(f"torch {torch.__version__}, gymnasium {gym.__version__}, seed {seed}")
print(f"episodes {ran}, env steps {steps}, capped {capped}, wall {wall:.2f} s")
print(f"per episode {wall / ran * 1e3:.2f} ms, per step {wall / steps * 1e6:.1f} us")
print(f"last-10 mean return {np.mean(returns[-10:]):.1f}")
# A run cut by a step budget is not the benchmark's work (a number of episodes).
if budget is None:
    record(
        "13.7.2",
        [(f"dqn_training/faithful_{episodes}_episodes", wall / steps, "one environment step of the chapter's DQN loop", True)],
    )
