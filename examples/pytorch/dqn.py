"""A small DQN in PyTorch on scoe_env: the network, its training loop, greedy
play and the ONNX export that `scoe certify --onnx` reads.

The network is the shape the project's ONNX importer maps onto its own
(docs/onnx.md): ReLU convolutions (3x3, stride 1, no padding, the same
number of filters each), a flatten, one ReLU dense layer and 6 linear
Q-values, so only Conv, Relu, Flatten and Gemm appear in the graph. The
learner follows the project's `fast` preset where that is cheap to write:
Double DQN, Huber loss, rewards scaled by 0.01, discount 0.85, soft target
updates, gradient clipping (no prioritized replay, no dueling head).
"""

import time
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

import scoe_env


@dataclass
class Config:
    episodes: int = 3000          # training episodes, each on a fresh random scenario
    seed: int = 1                 # torch, exploration and the scenario stream
    conv_layers: int = 3
    filters: int = 32
    dense_units: int = 128
    learning_rate: float = 5e-4
    adam_epsilon: float = 1e-7
    gamma: float = 0.85
    reward_scale: float = 0.01
    huber_delta: float = 1.0
    grad_clip_norm: float = 10.0
    target_tau: float = 0.005
    epsilon_start: float = 1.0
    epsilon_end: float = 0.1
    epsilon_decay_actions: int = 40_000
    replay_capacity: int = 50_000
    batch_size: int = 32
    train_every: int = 4          # actions per gradient step
    warmup: int = 1_000           # transitions before the first gradient step


class QNetwork(nn.Module):
    def __init__(self, obs_shape, num_actions, cfg: Config):
        super().__init__()
        planes, rows, cols = obs_shape
        layers = []
        for i in range(cfg.conv_layers):
            layers += [nn.Conv2d(planes if i == 0 else cfg.filters, cfg.filters, 3),
                       nn.ReLU()]
        rows -= 2 * cfg.conv_layers
        cols -= 2 * cfg.conv_layers
        if rows < 1 or cols < 1:
            raise ValueError(f"conv_layers: {cfg.conv_layers} 3x3 'valid' layers "
                             f"do not fit the {obs_shape[1]}x{obs_shape[2]} grid")
        layers += [nn.Flatten(), nn.Linear(cfg.filters * rows * cols, cfg.dense_units),
                   nn.ReLU(), nn.Linear(cfg.dense_units, num_actions)]
        self.layers = nn.Sequential(*layers)

    def forward(self, x):
        return self.layers(x)


class Replay:
    """Transitions as uint8 observations (every plane value is a small count)."""

    def __init__(self, capacity, obs_shape):
        self.obs = np.zeros((capacity, *obs_shape), np.uint8)
        self.next = np.zeros((capacity, *obs_shape), np.uint8)
        self.action = np.zeros(capacity, np.int64)
        self.reward = np.zeros(capacity, np.float32)
        self.terminal = np.zeros(capacity, np.float32)
        self.size = 0
        self.pos = 0

    def add(self, obs, action, reward, next_obs, terminal):
        i = self.pos
        self.obs[i] = obs
        self.next[i] = next_obs
        self.action[i] = action
        self.reward[i] = reward
        self.terminal[i] = terminal
        self.pos = (i + 1) % len(self.action)
        self.size = min(self.size + 1, len(self.action))

    def sample(self, rng, n):
        idx = rng.integers(0, self.size, n)
        f = lambda a: torch.from_numpy(a[idx].astype(np.float32))
        return (f(self.obs), torch.from_numpy(self.action[idx]),
                torch.from_numpy(self.reward[idx]), f(self.next),
                torch.from_numpy(self.terminal[idx]))


def greedy(net, obs):
    with torch.no_grad():
        return int(net(torch.from_numpy(obs).unsqueeze(0)).argmax(1))


def train(cfg: Config, log=print, log_every_s=10.0):
    """Trains on fresh random scenarios (the stream of `scoe scenario sample
    --seed cfg.seed`); returns the online network and the training record."""
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    env = scoe_env.FactoryEnv()
    shape = env.observation_space.shape
    n = env.action_space.n
    online = QNetwork(shape, n, cfg)
    target = QNetwork(shape, n, cfg)
    target.load_state_dict(online.state_dict())
    opt = torch.optim.Adam(online.parameters(), lr=cfg.learning_rate,
                           eps=cfg.adam_epsilon, foreach=True)
    online_params = list(online.parameters())
    target_params = list(target.parameters())
    replay = Replay(cfg.replay_capacity, shape)
    huber = nn.HuberLoss(delta=cfg.huber_delta)
    actions = grad_steps = 0
    recent = []
    start = last_log = time.monotonic()
    obs, _ = env.reset(seed=cfg.seed)
    for episode in range(1, cfg.episodes + 1):
        while True:
            t = min(actions, cfg.epsilon_decay_actions) / cfg.epsilon_decay_actions
            eps = cfg.epsilon_start * (cfg.epsilon_end / cfg.epsilon_start) ** t
            a = int(rng.integers(n)) if rng.random() < eps else greedy(online, obs)
            nxt, r, terminated, truncated, info = env.step(a)
            replay.add(obs, a, r * cfg.reward_scale, nxt, terminated)
            actions += 1
            obs = nxt
            if replay.size >= cfg.warmup and actions % cfg.train_every == 0:
                s, act, rew, s2, term = replay.sample(rng, cfg.batch_size)
                with torch.no_grad():
                    best = online(s2).argmax(1, keepdim=True)
                    q_next = target(s2).gather(1, best).squeeze(1)
                    y = rew + cfg.gamma * (1 - term) * q_next
                q = online(s).gather(1, act.unsqueeze(1)).squeeze(1)
                loss = huber(q, y)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                nn.utils.clip_grad_norm_(online_params, cfg.grad_clip_norm)
                opt.step()
                with torch.no_grad():
                    torch._foreach_mul_(target_params, 1 - cfg.target_tau)
                    torch._foreach_add_(target_params, online_params,
                                        alpha=cfg.target_tau)
                grad_steps += 1
            if terminated or truncated:
                break
        recent = (recent + [(info["score"], info["success"])])[-100:]
        now = time.monotonic()
        if now - last_log >= log_every_s or episode == cfg.episodes:
            last_log = now
            log(f"episode {episode}: epsilon {eps:.3f}, last 100: mean return "
                f"{np.mean([s for s, _ in recent]):.1f}, success "
                f"{100 * np.mean([ok for _, ok in recent]):.0f}%; {actions} actions, "
                f"{grad_steps} gradient steps, {now - start:.0f} s")
        obs, _ = env.reset()
    return online, {"actions": actions, "gradient_steps": grad_steps,
                    "seconds": time.monotonic() - start}


def play(net, scenarios, space=None):
    """The greedy agent on each scenario (ids or text), all side by side, one
    batched forward pass per step: a list of (success, score) per scenario."""
    envs = [scoe_env.FactoryEnv(space) for _ in scenarios]
    obs = [env.reset(options={"scenario": s})[0] for env, s in zip(envs, scenarios)]
    out = [None] * len(envs)
    live = list(range(len(envs)))
    with torch.no_grad():
        while live:
            q = net(torch.from_numpy(np.stack([obs[i] for i in live])))
            still = []
            for i, a in zip(live, q.argmax(1).tolist()):
                obs[i], _, terminated, truncated, info = envs[i].step(a)
                if terminated or truncated:
                    out[i] = (info["success"], info["score"])
                else:
                    still.append(i)
            live = still
    return out


def export_onnx(net, obs_shape, path):
    """The ONNX graph `scoe certify --onnx` reads: input "observation"
    [N, 5, rows, cols], output "q_values" [N, 6], N symbolic."""
    net.eval()
    torch.onnx.export(net, torch.zeros(1, *obs_shape), path,
                      input_names=["observation"], output_names=["q_values"],
                      dynamic_axes={"observation": {0: "N"}, "q_values": {0: "N"}},
                      opset_version=13)
