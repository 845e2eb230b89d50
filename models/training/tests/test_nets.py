"""Network structure: paper sizes, causality, learnable initialisation, TSN masking."""
import pytest
import torch

from simucap_train import layout as L
from simucap_train.config import CONFIGS, get_config
from simucap_train.nets import TSN, TSN_FEATURES, SimuCap, TsnStep


def _inputs(b, t, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(b, t, L.INPUT_DIM, generator=g), torch.randn(b, L.POSE_DIM, generator=g), torch.randn(b, L.VEL_DIM, generator=g)


def test_paper_sizes():
    cfg = get_config("full")
    m = SimuCap(cfg)
    vrn = m.nets["vrn"]
    assert [l.out_features for l in vrn.mlp if isinstance(l, torch.nn.Linear)] == [256, 128, 64]
    assert vrn.lstm.hidden_size == 256 and vrn.lstm.num_layers == 2 and not vrn.lstm.bidirectional
    fcn = [l.out_features for l in vrn.init.fcn if isinstance(l, torch.nn.Linear)]
    assert fcn == [128, 128, 2 * 2 * 256]
    for r in ("upper", "torso", "lower"):
        net = m.nets[f"region_{r}"]
        assert [l.out_features for l in net.mlp if isinstance(l, torch.nn.Linear)] == [256, 128, 64]
        assert net.lstm.hidden_size == 256 and net.lstm.num_layers == 2
    assert m.nets["prn"].lstm.hidden_size == 256
    t = TSN(cfg.tsn)
    assert (cfg.tsn.layers, cfg.tsn.heads, cfg.tsn.d_model) == (4, 8, 512) and len(t.layers) == 4
    assert [n.name for n in get_config("old").nets] == ["prn", "cfn", "ven"]
    assert all(n.init is None for n in get_config("old").nets)
    assert get_config("kinematic").tsn is None and get_config("old_tsn").tsn is not None


@pytest.mark.parametrize("name", CONFIGS)
def test_outputs_and_causality(name):
    torch.manual_seed(0)
    m = SimuCap(get_config(name, tiny=True)).eval()
    x, p, v = _inputs(2, 40)
    with torch.no_grad():
        out, raw = m(x, p, v)
        x2 = x.clone()
        x2[:, 25:] += 1.0
        out2, _ = m(x2, p, v)
    assert out["pose"].shape == (2, 40, 90) and out["contact"].shape == (2, 40, 2) and out["jvel"].shape == (2, 40, 72)
    assert torch.all((out["contact"] >= 0) & (out["contact"] <= 1))
    assert torch.allclose(torch.sigmoid(raw["contact"]), out["contact"])
    for k in out:
        assert torch.equal(out[k][:, :25], out2[k][:, :25]), f"{k} depends on the future"
        assert not torch.allclose(out[k][:, 25:], out2[k][:, 25:]), f"{k} ignores its input"


def test_learnable_init_changes_state_only_through_init_inputs():
    torch.manual_seed(0)
    m = SimuCap(get_config("full", tiny=True)).eval()
    x, p, v = _inputs(1, 10)
    with torch.no_grad():
        a, _ = m(x, p, v)
        b, _ = m(x, p + 0.5, v)
        c, _ = m(x, p, v + 0.5)
    assert not torch.allclose(a["pose"], b["pose"])
    assert not torch.allclose(a["vel"], c["vel"])  # the VRN's init reads the initial velocity
    assert torch.equal(a["g"], b["g"])  # the GFE is per frame


def test_tsn_every_token_is_a_shorter_window_and_causal():
    """Within one window, token k == the newest token of a window holding frames <= k (front-padded
    with garbage marked invalid): the start of a clip, where the cache is still filling."""
    torch.manual_seed(0)
    spec = get_config("full", tiny=True).tsn
    spec.layers = 2  # depth matters for the receptive field: test with more than one layer
    tsn = TSN(spec).eval()
    w = spec.window
    win = torch.randn(1, w, TSN_FEATURES)
    with torch.no_grad():
        allt = tsn(win, torch.ones(1, w), all_tokens=True)[0]
        assert torch.allclose(allt[-1], tsn(win, torch.ones(1, w))[0])
        for k in range(w):
            short = torch.full((1, w, TSN_FEATURES), 7.0)
            valid = torch.zeros(1, w)
            short[0, w - k - 1 :] = win[0, : k + 1]
            valid[0, w - k - 1 :] = 1
            y = tsn(short, valid)[0]
            assert torch.allclose(y, allt[k], atol=1e-5), (k, y, allt[k])
        w2 = win.clone()
        w2[0, 5:] += 3.0
        allt2 = tsn(w2, torch.ones(1, w), all_tokens=True)[0]
    assert torch.equal(allt[:5], allt2[:5])
    assert not torch.allclose(allt[5:], allt2[5:])


def test_tsn_step_with_its_cache_is_the_sliding_window_model():
    """TsnStep one frame at a time (ring-ordered cache, ages, empty slots) == TSN over the whole clip;
    and the receptive field is exactly layers * (W - 1) + 1 frames."""
    torch.manual_seed(1)
    spec = get_config("full", tiny=True).tsn
    spec.layers = 3
    tsn = TSN(spec).eval()
    step = TsnStep(tsn)
    w, n = spec.window, 7 * spec.window
    slots, dk = w - 1, spec.d_model // spec.heads
    seq = torch.randn(1, n, TSN_FEATURES)
    with torch.no_grad():
        ref = tsn(seq, torch.ones(1, n), all_tokens=True)[0]
        kv = torch.zeros(spec.layers, 2, spec.heads, slots, dk)
        age, valid = torch.arange(1, slots + 1).float(), torch.zeros(slots)
        for t in range(n):
            y, new = step(seq[:, t], kv, age, valid)
            assert torch.allclose(y[0], ref[t], atol=1e-5), (t, y, ref[t])
            s = t % slots
            kv[:, :, :, s] = new
            age += 1
            age[s], valid[s] = 1, 1
        rf = spec.layers * (w - 1) + 1
        moved = seq.clone()
        moved[0, 0] += 5.0
        out = tsn(moved, torch.ones(1, n), all_tokens=True)[0]
    assert not torch.allclose(out[rf - 1], ref[rf - 1])
    assert torch.equal(out[rf:], ref[rf:])
