"""The chapter's 13.6.4 loop (Q-learning on Taxi-v3), timed; no plotting. gymnasium==1.2.3."""
import sys, time, json
from record import record
import gymnasium as gym
import numpy as np

episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
t0 = time.perf_counter()
env = gym.make('Taxi-v3')
alpha, gamma, epsilon = 0.1, 0.99, 0.1
Q = np.zeros((env.observation_space.n, env.action_space.n))
episode_rewards = []
for episode in range(episodes):
    state, _ = env.reset()
    total_reward = 0
    done = False
    while not done:
        action = np.argmax(Q[state]) if np.random.rand() > epsilon else env.action_space.sample()
        next_state, reward, done, _, _ = env.step(action)
        Q[state, action] += alpha * (reward + gamma * np.max(Q[next_state]) - Q[state, action])
        state = next_state
        total_reward += reward
    episode_rewards.append(total_reward)
seconds = time.perf_counter() - t0
record("13.6.4", [("taxi_q_learning_1000_episodes", seconds * 1000 / episodes, "1,000 Q-learning episodes")])
print(json.dumps({"section": "13.6.4", "episodes": episodes, "seconds": seconds,
                  "last_100_mean": float(np.mean(episode_rewards[-100:]))}))
