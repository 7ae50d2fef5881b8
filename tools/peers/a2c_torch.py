"""Peer timing for 13.8.3: the chapter's A2C loop on MountainCar-v0 (gymnasium==1.2.3,
PyTorch), without rendering or plotting, for a fixed number of episodes, single-threaded.

    OMP_NUM_THREADS=1 python tools/peers/a2c_torch.py [episodes] [seed]
"""

import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.nn as nn  # noqa: E402
import torch.optim as optim  # noqa: E402
from record import printout, record  # noqa: E402

torch.set_num_threads(1)
episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 50
seed = int(sys.argv[2]) if len(sys.argv) > 2 else 0
torch.manual_seed(seed)
np.random.seed(seed)
env = gym.make("MountainCar-v0")
env.reset(seed=seed)
hidden, lr, gamma, lam, vf_coef, ent_coef, max_steps, bonus = 256, 7e-4, 0.99, 0.95, 0.5, 0.01, 200, 10.0


class RunningNorm:
    def __init__(self, shape):
        self.mean = np.zeros(shape, "float64")
        self.var = np.ones(shape, "float64")
        self.count = 1e-4

    def update(self, batch):
        batch = np.asarray(batch, dtype="float64")
        bm, bv, bc = np.mean(batch, axis=0), np.var(batch, axis=0), batch.shape[0]
        delta = bm - self.mean
        tot = self.count + bc
        m2 = self.var * self.count + bv * bc + np.square(delta) * self.count * bc / tot
        self.var = m2 / tot
        self.mean += delta * bc / tot
        self.count = tot

    def normalize(self, x):
        return (x - self.mean) / np.sqrt(self.var + 1e-8)


class ActorCritic(nn.Module):
    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(2, hidden)
        self.fc2 = nn.Linear(hidden, hidden)
        self.actor = nn.Linear(hidden, 3)
        self.critic = nn.Linear(hidden, 1)

    def forward(self, x):
        x = torch.relu(self.fc2(torch.relu(self.fc1(x))))
        return self.actor(x), self.critic(x)


net = ActorCritic()
opt = optim.RMSprop(net.parameters(), lr=lr)
norm = RunningNorm((2,))
critic_w0 = net.critic.weight.detach().clone()
start, steps = time.perf_counter(), 0
for episode in range(episodes):
    state, _ = env.reset()
    states, log_probs, values, rewards, entropies = [state.copy()], [], [], [], []
    done, step = False, 0
    while not done and step < max_steps:
        logits, v = net(torch.FloatTensor(norm.normalize(state)))
        dist = torch.softmax(logits, dim=0)
        a = torch.multinomial(dist, 1).item()
        log_probs.append(torch.log(dist[a]))
        entropies.append(-torch.sum(dist * torch.log(dist + 1e-10)))
        nxt, r, done, _, _ = env.step(a)
        r += bonus * abs(nxt[1])
        values.append(v)
        rewards.append(r)
        states.append(nxt.copy())
        state = nxt
        step += 1
    steps += step
    norm.update(np.array(states))
    _, nv = net(torch.FloatTensor(norm.normalize(state)))
    nv = nv.item()
    values = torch.cat(values).squeeze()
    adv, gae = [], 0
    for t in reversed(range(len(rewards))):
        nnt = 1.0 - done if t == len(rewards) - 1 else 1.0
        nxv = nv if t == len(rewards) - 1 else values[t + 1]
        delta = rewards[t] + gamma * nxv * nnt - values[t]
        gae = delta + gamma * lam * nnt * gae
        adv.insert(0, gae)
    adv = torch.FloatTensor(adv)
    returns = adv + values
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    actor_loss = -(torch.stack(log_probs) * adv).mean() + ent_coef * -torch.stack(entropies).mean()
    critic_loss = nn.MSELoss()(values, returns)
    loss = actor_loss + vf_coef * critic_loss
    opt.zero_grad()
    loss.backward()
    opt.step()
elapsed = time.perf_counter() - start
change = (net.critic.weight.detach() - critic_w0).abs().max().item()
print(f"{episodes} episodes ({steps} steps) in {elapsed:.2f} s: {1000 * elapsed / episodes:.1f} ms per episode; critic head max |change| = {change:.3e}")
printout("13.8.3", {"seed": seed, "episodes": episodes, "steps": steps, "critic_head_max_change": change})
record("13.8.3", [("pg/a2c_episode_update", elapsed / episodes, "one MountainCar episode (up to 200 steps) and its update")])
