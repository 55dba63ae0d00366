"""The objectives' schedules and samplers against closed forms: DDIM with an oracle and on Gaussian data
(100 steps and 10 of 100), Euler flow matching on Gaussian data."""

from __future__ import annotations

import math

import pytest
import torch

from advdex_policy.diffusion import (
    cosine_alphas_cumprod,
    ddim_sample,
    ddim_timesteps,
    ddpm_noising,
    euler_sample,
    flow_noising,
    flow_times,
)

ABAR = cosine_alphas_cumprod(100)
MU, SIGMA = 1.5, 0.5  # the Gaussian "data" of the sampler tests


def test_cosine_schedule_matches_its_closed_form():
    def f(t):
        return math.cos((t / 100 + 0.008) / 1.008 * math.pi / 2) ** 2

    assert ABAR.shape == (100,) and torch.all(ABAR[1:] < ABAR[:-1])
    for t in (0, 10, 50, 90):  # the 0.999 cap on beta only binds at the very end
        assert ABAR[t].item() == pytest.approx(f(t + 1) / f(0), rel=1e-5)
    assert ABAR[0] > 0.999 and ABAR[-1] < 1e-5


def test_ddim_timesteps_are_leading_spaced():
    assert ddim_timesteps(100, 10) == [90, 80, 70, 60, 50, 40, 30, 20, 10, 0]
    assert ddim_timesteps(100, 100) == list(range(99, -1, -1))


@pytest.mark.parametrize("steps", [10, 100])
def test_ddim_with_an_oracle_recovers_x0_exactly(steps):
    x0 = torch.randn(4, 16, 108)

    def oracle(x, t):
        a = ABAR[t].view(-1, 1, 1)
        return (x - a.sqrt() * x0) / (1 - a).sqrt()

    out = ddim_sample(oracle, torch.randn(4, 16, 108), ABAR, steps, clip=0.0, prediction="eps")
    torch.testing.assert_close(out, x0, atol=1e-4, rtol=0)


@pytest.mark.parametrize(("steps", "tol"), [(100, 0.015), (10, 0.12)])
def test_ddim_maps_noise_to_gaussian_data(steps, tol):
    """With the exact eps of N(MU, SIGMA^2) data, DDIM's deterministic flow carries N(0, 1) onto it: closely in
    100 steps; 10 of 100 steps leave a discretisation error (std 0.44 for 0.5, mean 1.40 for 1.5)."""

    def eps(x, t):
        a = ABAR[t].view(-1, 1)
        return (1 - a).sqrt() * (x - a.sqrt() * MU) / (a * SIGMA**2 + 1 - a)

    noise = torch.randn(20000, 1, generator=torch.Generator().manual_seed(0))
    out = ddim_sample(eps, noise, ABAR, steps, prediction="eps")
    assert out.mean().item() == pytest.approx(MU, abs=tol)
    assert out.std().item() == pytest.approx(SIGMA, abs=tol)


@pytest.mark.parametrize(("steps", "tol"), [(200, 0.01), (10, 0.08)])
def test_euler_flow_maps_noise_to_gaussian_data(steps, tol):
    """x_t = t eps + (1 - t) x0; the exact velocity E[eps - x0 | x_t] of N(MU, SIGMA^2) data."""

    def velocity(x, t):
        t = t.view(-1, 1)
        var = t**2 + (1 - t) ** 2 * SIGMA**2
        centred = x - (1 - t) * MU
        return t * centred / var - (MU + (1 - t) * SIGMA**2 * centred / var)

    out = euler_sample(velocity, torch.randn(20000, 1, generator=torch.Generator().manual_seed(0)), steps)
    assert out.mean().item() == pytest.approx(MU, abs=tol)
    assert out.std().item() == pytest.approx(SIGMA, abs=tol)


def test_noising_and_training_targets():
    x0, noise = torch.randn(8, 4, 3), torch.randn(8, 4, 3)
    t = torch.arange(8) * 12
    x_t, target = ddpm_noising(x0, noise, t, ABAR, prediction="eps")
    a = ABAR[t].view(-1, 1, 1)
    torch.testing.assert_close(x_t, a.sqrt() * x0 + (1 - a).sqrt() * noise)
    assert target is noise
    times = flow_times(1000, torch.device("cpu"), torch.Generator().manual_seed(0))
    assert times.min() >= 0.001 and times.max() <= 1.0 and times.mean() > 0.55  # Beta(1.5, 1): mean 0.6
    x_t, velocity = flow_noising(x0, noise, torch.ones(8))
    torch.testing.assert_close(x_t, noise)
    torch.testing.assert_close(velocity, noise - x0)


@pytest.mark.parametrize("prediction", ["x0", "eps"])
@pytest.mark.parametrize("clip", [0.0, 1.0])
def test_ddim_matches_diffusers_ddim_scheduler(prediction, clip):
    """Our DDIM and diffusers' DDIMScheduler (the reference implementation) on the same model outputs: the
    same cosine schedule, "leading" 10 of 100 steps, eta 0, abar = 1 after the last step, x0 clipped."""
    from diffusers import DDIMScheduler

    scheduler = DDIMScheduler(
        num_train_timesteps=100,
        beta_schedule="squaredcos_cap_v2",
        clip_sample=clip > 0,
        clip_sample_range=clip or 1.0,
        set_alpha_to_one=True,
        steps_offset=0,
        prediction_type="sample" if prediction == "x0" else "epsilon",
        timestep_spacing="leading",
    )
    torch.testing.assert_close(scheduler.alphas_cumprod, ABAR, atol=1e-6, rtol=0)
    scheduler.set_timesteps(10)
    weights = torch.randn(3, 3, generator=torch.Generator().manual_seed(1))

    def model(x, t):  # any deterministic function of (x, t) will do
        return torch.tanh(x @ weights) * (1 + t.view(-1, 1, 1) / 100)

    x = torch.randn(2, 5, 3, generator=torch.Generator().manual_seed(0))
    ours = ddim_sample(model, x.clone(), ABAR, 10, clip, prediction=prediction)
    theirs = x.clone()
    assert scheduler.timesteps.tolist() == ddim_timesteps(100, 10)
    for t in scheduler.timesteps:
        theirs = scheduler.step(model(theirs, t.repeat(len(theirs))), t, theirs, eta=0.0).prev_sample
    torch.testing.assert_close(ours, theirs, atol=1e-5, rtol=1e-5)
