"""The chapter's 13.6.1 loop (every-visit MC control on Blackjack-v1), timed; no plotting.
gymnasium==1.2.3. The chapter's sum<12 aliasing is kept (it is the same code)."""
import sys, time, json
from record import record
import gymnasium as gym
import numpy as np

num_episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 100000
t0 = time.perf_counter()
env = gym.make('Blackjack-v1')
epsilon, gamma = 0.1, 1.0
Q = np.zeros((10, 10, 2, 2))
counts = np.zeros((10, 10, 2, 2))

def state_to_index(state):
    player_sum, dealer_card, usable_ace = state
    return (player_sum - 12, dealer_card - 1, int(usable_ace))

def epsilon_greedy_policy(state, epsilon):
    if np.random.rand() < epsilon:
        return np.random.randint(2)
    return np.argmax(Q[state_to_index(state)])

episode_returns, avg_returns = [], []
for episode in range(num_episodes):
    trajectory = []
    state, _ = env.reset()
    done = False
    while not done:
        action = epsilon_greedy_policy(state, epsilon)
        next_state, reward, done, _, _ = env.step(action)
        trajectory.append((state, action, reward))
        state = next_state
    episode_returns.append(sum(r for _, _, r in trajectory))
    G = 0
    for t in reversed(range(len(trajectory))):
        state, action, reward = trajectory[t]
        G = reward + gamma * G
        idx = state_to_index(state)
        counts[idx + (action,)] += 1
        Q[idx + (action,)] += (G - Q[idx + (action,)]) / counts[idx + (action,)]
    if episode % 100 == 0:
        avg_returns.append(np.mean(episode_returns[-100:]) if episode >= 100 else 0)
seconds = time.perf_counter() - t0
print(json.dumps({"section": "13.6.1", "episodes": num_episodes, "seconds": seconds}))
record("13.6.1", [("blackjack_mc_1000_episodes", seconds * 1000 / num_episodes, "1,000 episodes of MC control")])
