"""The chapter's 13.6.3 loop (SARSA on CliffWalking-v1), timed; no plotting. gymnasium==1.2.3."""
import sys, time, json
from record import record
import gymnasium as gym
import numpy as np

episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 500
t0 = time.perf_counter()
env = gym.make('CliffWalking-v1')
alpha, gamma, epsilon = 0.5, 1.0, 0.1
Q = np.zeros((env.observation_space.n, env.action_space.n))
episode_rewards = []
for episode in range(episodes):
    state, _ = env.reset()
    action = np.argmax(Q[state]) if np.random.rand() > epsilon else env.action_space.sample()
    total_reward = 0
    done = False
    while not done:
        next_state, reward, done, _, _ = env.step(action)
        next_action = np.argmax(Q[next_state]) if np.random.rand() > epsilon else env.action_space.sample()
        Q[state, action] += alpha * (reward + gamma * Q[next_state, next_action] - Q[state, action])
        state, action = next_state, next_action
        total_reward += reward
    episode_rewards.append(total_reward)
seconds = time.perf_counter() - t0
record("13.6.3", [("cliff_sarsa_500_episodes", seconds * 500 / episodes, "500 SARSA episodes")])
print(json.dumps({"section": "13.6.3", "episodes": episodes, "seconds": seconds,
                  "last_100_mean": float(np.mean(episode_rewards[-100:]))}))
