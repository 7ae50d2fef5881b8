"""Peer timing for 13.8.2: the chapter's REINFORCE-with-baseline loop on Pendulum-v1
(gymnasium==1.2.3, PyTorch), without plotting, for a fixed number of updates, single-threaded.

The loop is the chapter's, unchanged (four 300-step episodes per update, returns over their
concatenation, the [n, 1] x [n] broadcast in the actor loss). It also prints the shapes that
the actor loss multiplies, which is how the broadcast shows itself.

    OMP_NUM_THREADS=1 python tools/peers/reinforce_torch.py [updates] [seed]
"""

import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.nn as nn  # noqa: E402
import torch.nn.functional as F  # noqa: E402
import torch.optim as optim  # noqa: E402
from record import printout, record  # noqa: E402
from torch.distributions import Normal  # noqa: E402

torch.set_num_threads(1)
updates = int(sys.argv[1]) if len(sys.argv) > 1 else 20
seed = int(sys.argv[2]) if len(sys.argv) > 2 else 42
torch.manual_seed(seed)
np.random.seed(seed)
env = gym.make("Pendulum-v1")
env.reset(seed=seed)
hidden, gamma, max_steps, beta, clip, num_envs = 128, 0.99, 300, 0.01, 1.0, 4


class PolicyNet(nn.Module):
    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(3, hidden)
        self.fc2 = nn.Linear(hidden, hidden)
        self.fc_mu = nn.Linear(hidden, 1)
        self.fc_sigma = nn.Linear(hidden, 1)

    def forward(self, x):
        x = torch.relu(self.fc2(torch.relu(self.fc1(x))))
        return 2 * torch.tanh(self.fc_mu(x)), F.softplus(self.fc_sigma(x)) + 1e-5


class ValueNet(nn.Module):
    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(3, hidden)
        self.fc2 = nn.Linear(hidden, hidden)
        self.fc3 = nn.Linear(hidden, 1)

    def forward(self, x):
        return self.fc3(torch.relu(self.fc2(torch.relu(self.fc1(x)))))


policy, value = PolicyNet(), ValueNet()
actor_optim = optim.AdamW(policy.parameters(), lr=3e-4)
critic_optim = optim.AdamW(value.parameters(), lr=1e-3)
criterion = nn.MSELoss()
start = time.perf_counter()
for update in range(updates):
    all_lp, all_r, all_v, all_h = [], [], [], []
    batch_rewards = 0.0
    for _ in range(num_envs):
        state, _ = env.reset()
        done, step = False, 0
        while not done and step < max_steps:
            s = torch.FloatTensor(state)
            mu, sigma = policy(s)
            dist = Normal(mu, sigma)
            a = dist.sample()
            all_lp.append(dist.log_prob(a))
            all_h.append(dist.entropy())
            all_v.append(value(s))
            state, r, done, _, _ = env.step([a.item()])
            all_r.append(r)
            batch_rewards += r
            step += 1
    returns, g = [], 0.0
    for r in reversed(all_r):
        g = r + gamma * g
        returns.insert(0, g)
    returns = torch.FloatTensor(returns)
    values = torch.cat(all_v).squeeze()
    adv = returns - values.detach()
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    lp = torch.stack(all_lp)
    if update == 0:
        print(f"log_probs {tuple(lp.shape)} x advantages {tuple(adv.shape)} -> {tuple((lp * adv).shape)}; sum(adv) = {adv.sum().item():.3e}")
        first = {
            "log_probs_shape": list(lp.shape),
            "advantages_shape": list(adv.shape),
            "product_shape": list((lp * adv).shape),
            "advantages_sum": adv.sum().item(),
            "advantages_abs_sum": adv.abs().sum().item(),
        }
    actor_loss = -torch.sum(lp * adv) - beta * torch.mean(torch.stack(all_h))
    actor_optim.zero_grad()
    actor_loss.backward()
    torch.nn.utils.clip_grad_norm_(policy.parameters(), clip)
    actor_optim.step()
    critic_loss = criterion(values, returns)
    critic_optim.zero_grad()
    critic_loss.backward()
    torch.nn.utils.clip_grad_norm_(value.parameters(), clip)
    critic_optim.step()
    if update % 10 == 0:
        print(f"update {update}: avg reward {batch_rewards / num_envs:.2f}, entropy {torch.mean(torch.stack(all_h)).item():.2f}")
elapsed = time.perf_counter() - start
print(f"{updates} updates in {elapsed:.2f} s: {1000 * elapsed / updates:.1f} ms per update (1200 env steps each)")
printout("13.8.2-reinforce", {"seed": seed, "updates": updates, "first_update": first})
record("13.8.2-reinforce", [("pg/reinforce_update_faithful", elapsed / updates, "one update: 4 x 300 Pendulum steps, actor and critic steps")])
