#!/usr/bin/env python3
"""The trainer's benchmark beside PyTorch's, in one run on one machine (issue 15).

    python3 docs/bench/side_by_side.py [--data ../shared/datasets] [--threads 2] [--rpl-train PATH] [--rounds 3]

Runs `rpl-train bench --json` (building it with cargo unless --rpl-train names a binary), then the same work in
PyTorch with the same shapes and thread count, and prints both side by side with the machine's name. The pair
runs --rounds times, one after the other, and each figure is the best over the rounds (the shortest time, the
highest rate): a shared cloud host's speed drifts over minutes (the same build's (a) ran 0.16-0.27 s within
ten minutes on the AMD EPYC of 2026-12-22), and alternating the two keeps either from getting the host's good
minutes alone. Each round's (a) ratio is printed too.
The network is rpl-core's policy: 27 -> 256 -> 64 (tanh), an LSTM of 64 units, a linear head to 2 outputs
(host-train/src/bench.rs):

  (a) forward + backward through time over 250 trajectories of 200 steps (the surrogate's gradient; the
      output's cotangent is given, as in the Rust bench);
  (b) one Fisher-vector product J^T (J v) on 25 trajectories of 200 steps. The Rust side reuses the forward
      pass (TRPO's CG loop does). PyTorch is timed two ways and the faster counts: the usual double backward
      through a graph built once (its building not timed), and torch.func.jvp then vjp (which re-run the
      forward pass; that pass is also timed alone);
  a 1024^3 and a 2048^3 f32 matrix product, to name each library's arithmetic rate.

PyTorch's LSTM is timed on oneDNN and on its native kernels, and the faster counts.
Each figure is the best of the same number of repetitions as the Rust bench (5 for (a) and for (b)).
Needs `pip install torch` (CPU is enough).
"""
import argparse
import json
import os
import subprocess
import sys
import time


def best_of(n, f):
    best = float("inf")
    for _ in range(n):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def rust_bench(args):
    cmd = [args.rpl_train] if args.rpl_train else ["cargo", "run", "-q", "--release", "-p", "rpl-train", "--"]
    cmd += ["bench", "--json", "--threads", str(args.threads)]
    if args.data:
        cmd += ["--data", args.data]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def torch_bench(threads):
    import torch
    from torch import nn
    from torch.func import functional_call, jvp, vjp

    torch.set_num_threads(threads)
    torch.manual_seed(0)

    class Policy(nn.Module):
        def __init__(self):
            super().__init__()
            self.l1 = nn.Linear(27, 256)
            self.l2 = nn.Linear(256, 64)
            self.lstm = nn.LSTM(64, 64)
            self.head = nn.Linear(64, 2)

        def forward(self, obs):  # obs: (T, B, 27)
            x = torch.tanh(self.l2(torch.tanh(self.l1(obs))))
            h, _ = self.lstm(x)
            return self.head(h)

    net = Policy()
    n_params = sum(p.numel() for p in net.parameters())

    def gemm_gflops(n):
        a, b = torch.randn(n, n), torch.randn(n, n)
        a @ b
        return 2 * n**3 / best_of(5, lambda: a @ b) / 1e9

    # PyTorch's LSTM runs on oneDNN (mkldnn) or on its native kernels; each figure below is the faster of the
    # two, and the route is reported.
    def fastest(f, reps):
        results = []
        for onednn in (True, False):
            with torch.backends.mkldnn.flags(enabled=onednn):
                try:
                    work = f()
                    work()
                    results.append((best_of(reps, work), "oneDNN" if onednn else "native"))
                except (NotImplementedError, RuntimeError) as e:  # oneDNN's LSTM has no forward-mode AD
                    print(f"  (PyTorch, {'oneDNN' if onednn else 'native'} kernels: {str(e).splitlines()[0]})",
                          file=sys.stderr)
        return min(results)

    # (a) 250 x 200 steps, gradient of <mu, dmu>.
    obs = torch.randn(200, 250, 27)
    dmu = torch.randn(200, 250, 2)

    def fwd_bwd():
        def work():
            net.zero_grad(set_to_none=False)
            net(obs).backward(dmu)
        return work

    a, a_route = fastest(fwd_bwd, 5)

    # (b) J^T (J v) on 25 x 200 steps, two routes.
    sub = torch.randn(200, 25, 27)
    params = {k: p.detach() for k, p in net.named_parameters()}
    v = {k: torch.randn_like(p) for k, p in params.items()}
    ps = list(net.parameters())
    vs = [v[k] for k, _ in net.named_parameters()]

    def double_backward():
        # The usual PyTorch TRPO: the KL's gradient is built once per iteration with create_graph (not timed),
        # then each CG step differentiates <grad KL, v> once more. At mu = mu.detach() that is J^T J v.
        mu = net(sub)
        kl = 0.5 * ((mu - mu.detach()) ** 2).sum()
        g = torch.autograd.grad(kl, ps, create_graph=True)

        def work():
            return torch.autograd.grad(sum((gi * vi).sum() for gi, vi in zip(g, vs)), ps, retain_graph=True)
        return work

    def jvp_vjp():
        def mu_of(p):
            return functional_call(net, p, (sub,))

        def work():
            _, jv = jvp(mu_of, (params,), (v,))
            _, pull = vjp(mu_of, params)
            return pull(jv)
        return work

    b_double, b_double_route = fastest(double_backward, 5)
    b_jvp, b_jvp_route = fastest(jvp_vjp, 5)
    with torch.no_grad():
        b_forward = best_of(5, lambda: net(sub))
    return {
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "n_params": n_params,
        "gemm_1024_gflops": gemm_gflops(1024),
        "gemm_2048_gflops": gemm_gflops(2048),
        "forward_backward_50k_steps_s": a,
        "forward_backward_route": a_route,
        "fisher_vector_product_5k_steps_s": min(b_double, b_jvp),
        "fvp_double_backward_s": b_double,
        "fvp_double_backward_route": b_double_route,
        "fvp_jvp_vjp_s": b_jvp,
        "fvp_jvp_vjp_route": b_jvp_route,
        "forward_5k_steps_s": b_forward,
    }


def best(results):
    """Per figure, the best over rounds: the least time (keys ending in _s), the highest rate (GFLOP/s, steps/s);
    anything else as in the first round."""
    out = dict(results[0])
    for key, value in out.items():
        values = [r[key] for r in results if isinstance(r.get(key), (int, float))]
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not values:
            continue
        if key.endswith("_gflops") or key.endswith("_per_s"):
            out[key] = max(values)
        elif key.endswith("_s"):
            out[key] = min(values)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", help="the crowd data directory, for (c) and (d) on the training scenes")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--rpl-train", help="an rpl-train binary (default: cargo run --release)")
    p.add_argument("--rounds", type=int, default=3, help="rounds of the pair, alternating (default 3)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = p.parse_args()
    try:
        import torch  # noqa: F401
    except ImportError:
        sys.exit("side_by_side.py needs PyTorch: pip install torch")
    rounds = [(rust_bench(args), torch_bench(args.threads)) for _ in range(max(1, args.rounds))]
    rust, py = best([r for r, _ in rounds]), best([t for _, t in rounds])
    if args.json:
        print(json.dumps({"rpl_train": rust, "pytorch": py, "rounds": rounds}))
        return
    m = rust["machine"]
    print(f"machine: {m.get('cpu', '?')}, {m.get('logical_cpus', '?')} logical CPUs, "
          f"vector features: {' '.join(m.get('vector_features', []))}")
    print(f"threads: rpl-train {rust['threads']}, PyTorch {py['threads']} (torch {py['torch']})")
    print(f"{'':58}{'rpl-train':>12}{'PyTorch':>12}{'ratio':>8}")

    def row(name, r, t, unit, fmt):
        ratio = f"{r / t:.2f}" if r is not None and t is not None else ""
        rs = format(r, fmt) if r is not None else "-"
        ts = format(t, fmt) if t is not None else "-"
        print(f"{name:58}{rs:>10} {unit:1}{ts:>10} {unit:1}{ratio:>8}")

    row("f32 matrix product 1024^3 (GFLOP/s)", rust["gemm_1024_gflops"], py["gemm_1024_gflops"], " ", ".1f")
    row("f32 matrix product 2048^3 (GFLOP/s)", None, py["gemm_2048_gflops"], " ", ".1f")
    row("(a) forward + backward through time, 250 x 200 steps", rust["surrogate_forward_backward_50k_steps_s"],
        py["forward_backward_50k_steps_s"], "s", ".4f")
    print(f"    (PyTorch's LSTM on its {py['forward_backward_route']} kernels, the faster here)")
    row("(b) Fisher-vector product, 25 x 200 steps", rust["fisher_vector_product_5k_steps_s"],
        py["fisher_vector_product_5k_steps_s"], "s", ".4f")
    row(f"    PyTorch: double backward, graph built once ({py['fvp_double_backward_route']})", None,
        py["fvp_double_backward_s"], "s", ".4f")
    row(f"    PyTorch: torch.func.jvp then vjp ({py['fvp_jvp_vjp_route']})", None, py["fvp_jvp_vjp_s"], "s", ".4f")
    row("    PyTorch: the forward pass alone", None, py["forward_5k_steps_s"], "s", ".4f")
    row("(c) one training iteration, 50,000 steps", rust["training_iteration_s"], None, "s", ".2f")
    row("(d) rollouts (steps/s)", rust["rollout_steps_per_s"], None, " ", ".0f")
    a_key = ("surrogate_forward_backward_50k_steps_s", "forward_backward_50k_steps_s")
    print(f"best of {len(rounds)} rounds each; (a) per round: " + ", ".join(
        f"{r[a_key[0]]:.4f} / {t[a_key[1]]:.4f} = {r[a_key[0]] / t[a_key[1]]:.2f}" for r, t in rounds))
    print(f"network parameters: PyTorch {py['n_params']} (two LSTM biases per gate; rpl-core folds them into one)")


if __name__ == "__main__":
    main()
