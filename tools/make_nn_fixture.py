"""Records tests/fixtures/nn_torch.json: a small MLP trained for a few steps in PyTorch with each
optimiser rlbook implements, so that tests/suite/nn_torch.rs can check forward, backward, MSE and the
optimisers' update rules against PyTorch itself.

    tools/.venv/bin/python tools/make_nn_fixture.py
"""

import json
import pathlib

import torch
import torch.nn as nn

torch.manual_seed(0)
torch.set_num_threads(1)


def make_net(act):
    return nn.Sequential(nn.Linear(3, 8), act(), nn.Linear(8, 8), act(), nn.Linear(8, 2))


def flat(net):
    out = []
    for m in net:
        if isinstance(m, nn.Linear):
            out.append({"weight": m.weight.detach().flatten().tolist(), "bias": m.bias.detach().tolist()})
    return out


x = torch.rand(5, 3) * 2 - 1
t = torch.rand(5, 2) * 2 - 1
cases = []
configs = [
    ("adam", lambda p: torch.optim.Adam(p, lr=1e-2), None),
    ("adamw", lambda p: torch.optim.AdamW(p, lr=1e-2), None),
    ("adam_l2_eps", lambda p: torch.optim.Adam(p, lr=1e-2, eps=1e-5, weight_decay=0.1), 0.5),
    ("rmsprop", lambda p: torch.optim.RMSprop(p, lr=1e-2), None),
    (
        "rmsprop_centered_momentum",
        lambda p: torch.optim.RMSprop(p, lr=1e-2, alpha=0.9, eps=1e-5, momentum=0.9, centered=True, weight_decay=0.01),
        1.0,
    ),
]
for act_name, act in [("tanh", nn.Tanh), ("relu", nn.ReLU)]:
    base = make_net(act)
    init = flat(base)
    for name, make_opt, clip in configs:
        net = make_net(act)
        net.load_state_dict(base.state_dict())
        opt = make_opt(net.parameters())
        steps = []
        for _ in range(10):
            loss = nn.functional.mse_loss(net(x), t)
            opt.zero_grad()
            loss.backward()
            norm = None
            if clip is not None:
                norm = float(torch.nn.utils.clip_grad_norm_(net.parameters(), clip))
            opt.step()
            steps.append({"loss": float(loss.detach()), "grad_norm": norm, "params": flat(net)})
        cases.append({"activation": act_name, "optimizer": name, "clip": clip, "init": init, "steps": steps})

out = {
    "torch": torch.__version__,
    "x": x.flatten().tolist(),
    "t": t.flatten().tolist(),
    "batch": 5,
    "sizes": [3, 8, 8, 2],
    "cases": cases,
}
path = pathlib.Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "nn_torch.json"
path.write_text(json.dumps(out))
print(f"wrote {path} ({path.stat().st_size} bytes)")
