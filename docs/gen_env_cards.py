"""Write the environment cards of the documentation site: one page per registered id, ``docs/envs/<name>.md``.

A card is what ``gym.make(id)`` makes: the registration (entry points, episode length, the id's own kwargs), the
spaces and the reward range as the env reports them; the env class's docstring in Gymnasium's order (Description,
Action Space, Observation Space, Rewards, Starting State, Episode End, Arguments, Version History); then the info keys
after a reset and one step, and every constructor argument with its default. Nothing is typed twice: a changed
docstring, default or space changes the card. ``tests/test_docs.py`` checks that the committed cards are what this script writes.

Each card shows ``<name>.png``: frames of Basilisk's MRP PD flying the id (``pd_frames``), drawn by ``env.render()``.
The picture is not committed: ``docs/hooks.py`` renders it at every build (``frame_png``), so it cannot go stale.

Run: ``python docs/gen_env_cards.py`` (``make docs`` runs it), or ``--check`` to exit 1 if a card is stale.
"""

from __future__ import annotations

import argparse
import inspect
import io
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from attitude_gym import envs

OUT = Path(__file__).resolve().parent / "envs"
#: the card's picture: the PD episode from ``reset(seed=FRAME_SEED)``, its frames after these many steps (-1: the last)
FRAME_SEED = 0
FRAME_STEPS = (0, 20, -1)
#: the size of each frame [px]
FRAME_PX = 360


def _name(env_id: str) -> str:
    return env_id.split("/", 1)[1]


def _space(space: gym.Space) -> str:
    if isinstance(space, gym.spaces.Box):
        low, high = np.unique(space.low), np.unique(space.high)
        bounds = f"{low[0]:g}, {high[0]:g}" if low.size == 1 and high.size == 1 else "per-entry bounds"
        return f"`Box({bounds}, {space.shape}, {space.dtype})`"
    return f"`{space}`"


def _value(value: Any) -> str:
    if isinstance(value, np.ndarray):
        return f"array, shape {value.shape}" if value.size > 6 else np.array2string(value, separator=", ")
    return repr(value)


def _info_table(info: dict[str, Any], declared: list[tuple[str, str, str]]) -> list[str]:
    """The info entries as the env returns them (shape, dtype), with the unit and meaning their declaration gives."""
    docs = {key: (unit, doc) for key, unit, doc in declared}
    assert set(docs) == set(info), f"info keys {sorted(info)} are not the declared ones {sorted(docs)}"
    rows = ["| key | shape | dtype | unit | meaning |", "|---|---|---|---|---|"]
    for key, _, _ in declared:
        value = np.asarray(info[key])
        unit, doc = docs[key]
        cell = doc.replace("|", "\\|")  # a norm's bars would split the table cell
        rows.append(f"| `{key}` | {value.shape} | {value.dtype} | {unit} | {cell} |")
    return rows


def _docstring_body(cls: type) -> list[str]:
    """The class docstring below its summary line: its ``##`` sections are the card's (Description, Action Space, ...)."""
    doc = inspect.getdoc(cls) or ""
    return doc.splitlines()[1:]


def pd_frames(env_id: str) -> NDArray[np.uint8]:
    """Frames of MRP PD flying ``env_id``, side by side: ``(FRAME_PX, len(FRAME_STEPS) * FRAME_PX, 3)`` uint8.

    MRP PD is ``MRPFeedback.from_env`` with its default gains; the episode starts at ``reset(seed=FRAME_SEED)``; a
    frame is drawn after each of ``FRAME_STEPS`` steps as ``env.render()`` draws it (``envs.rendering.Renderer``, at
    ``FRAME_PX`` pixels).
    """
    from attitude_gym.agents import MRPFeedback
    from attitude_gym.envs.rendering import Renderer

    env = gym.make(env_id)
    renderer = Renderer("rgb_array", size=(FRAME_PX, FRAME_PX), title=_name(env_id))
    try:
        pd = MRPFeedback.from_env(env)
        obs, _ = env.reset(seed=FRAME_SEED)
        core = env.unwrapped.core
        frames = {0: renderer.draw(core.render_state(0)).copy()}
        step, done = 0, False
        while not done:
            obs, _, terminated, truncated, _ = env.step(pd.predict(obs, deterministic=True)[0])
            step, done = step + 1, terminated or truncated
            if step in FRAME_STEPS or done:
                frames[-1 if done else step] = renderer.draw(core.render_state(0)).copy()
    finally:
        renderer.close()
        env.close()
    return np.concatenate([frames[s] for s in FRAME_STEPS], axis=1)


def _when(step: int) -> str:
    return {0: "at the start", -1: "at the episode's last step"}.get(step, f"after {step} steps")


def frame_png(env_id: str) -> bytes:
    """``pd_frames(env_id)`` as a PNG file's bytes (the card's ``<name>.png``)."""
    from matplotlib.image import imsave

    out = io.BytesIO()
    imsave(out, pd_frames(env_id), format="png", metadata={"Software": None})
    return out.getvalue()


def card(env_id: str) -> str:
    """The Markdown card of ``env_id``."""
    spec = gym.spec(env_id)
    env = gym.make(env_id)
    try:
        _, info_reset = env.reset(seed=0)
        _, _, _, _, info_step = env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
        unwrapped = env.unwrapped
        cls = type(unwrapped)
        summary = (inspect.getdoc(cls) or "").splitlines()[0]
        signature = inspect.signature(cls)
        lines = [
            f"# {_name(env_id)}",
            "",
            "<!-- generated by docs/gen_env_cards.py from the registry and the env class; do not edit -->",
            "",
            f"{summary}",
            "",
            "| | |",
            "|---|---|",
            f"| id | `{env_id}` (from any process: `attitude_gym.envs:{env_id}`) |",
            f'| make | `gym.make("{env_id}")` after `import attitude_gym.envs` |',
            f'| vector | `gym.make_vec("{env_id}", num_envs=N, vectorization_mode="vector_entry_point")` |',
            f"| entry points | `{spec.entry_point}`, vector `{spec.vector_entry_point}` |",
            f"| registered kwargs | `{spec.kwargs or {}}` |",
            f"| max_episode_steps | {spec.max_episode_steps} (control period {unwrapped.control_period:g} s) |",
            f"| action space | {_space(env.action_space)} |",
            f"| observation space | {_space(env.observation_space)} |",
            f"| reward range per step | [{unwrapped.core.reward_range[0]:g}, {unwrapped.core.reward_range[1]:g}]; "
            f"a step that leaves the accurate range: {unwrapped.core.terminal_reward:g} |",
            f"| render modes | {', '.join(f'`{m}`' for m in cls.metadata.get('render_modes', []))} |",
            "",
            f"![MRP PD flying {_name(env_id)}]({_name(env_id)}.png)",
            "",
            f"MRP PD (`MRPFeedback.from_env(env)`, its default gains) flying it from `reset(seed={FRAME_SEED})`: the frames "
            f"`env.render()` draws {', '.join(_when(s) for s in FRAME_STEPS)} "
            "(body axes solid, reference axes dashed; the purple axis should point along the orange direction). "
            "The build renders it (`docs/hooks.py`).",
            "",
            *_docstring_body(cls),
            "",
            "## Info keys",
            "",
            "After `reset` (the same keys after every `step`):" if set(info_reset) == set(info_step) else "After one `step`:",
            "",
            *_info_table(info_step, unwrapped.core.info_entries()),
            "",
            "## Every argument and its default",
            "",
            "| argument | default |",
            "|---|---|",
            *(
                f"| `{name}` | `{_value(p.default)}` |"
                for name, p in signature.parameters.items()
                if p.default is not inspect.Parameter.empty
            ),
        ]
    finally:
        env.close()
    return "\n".join(lines).rstrip() + "\n"


def index() -> str:
    """The page listing every card."""
    lines = [
        "# Environments",
        "",
        "<!-- generated by docs/gen_env_cards.py; do not edit -->",
        "",
        "Every id is registered when `attitude_gym.envs` is imported. Each card lists what `gym.make` makes: spaces, "
        "info keys, arguments and their defaults, then the env's own documentation. "
        "[Every env argument](arguments.md) lists the arguments all ids share, with their accepted ranges.",
        "",
        "| id | action | observation | episode steps |",
        "|---|---|---|---|",
    ]
    for env_id in (*envs.ENV_IDS, *envs.WHEEL_ENV_IDS):
        env = gym.make(env_id)
        steps = gym.spec(env_id).max_episode_steps
        lines.append(f"| [{env_id}]({_name(env_id)}.md) | {env.action_space.shape} | {env.observation_space.shape} | {steps} |")
        env.close()
    return "\n".join(lines) + "\n"


def arguments() -> str:
    """The page of every env argument: what it accepts, its unit and default (``attitude_gym.envs.config.limits_table``)."""
    from attitude_gym.envs.config import limits_table

    return "\n".join(
        [
            "# Every env argument",
            "",
            "<!-- generated by docs/gen_env_cards.py from attitude_gym.envs.config; do not edit -->",
            "",
            "The arguments every id takes, each declared once in `attitude_gym.envs.config` (and an actuator's in its own",
            "`Arguments`): what it accepts, its unit, its default and what it means. A value outside is a `ValueError` that",
            "names the argument. [Limits and guarantees](../guide/limits.md) explains why each edge is where it is. The",
            "task arguments (`orbit_frame`, `fov_deg`, ...) are on each env's card.",
            "",
            limits_table(),
            "",
        ]
    )


def pages() -> dict[Path, str]:
    """Every generated page by its path."""
    out = {OUT / "index.md": index(), OUT / "arguments.md": arguments()}
    for env_id in (*envs.ENV_IDS, *envs.WHEEL_ENV_IDS):
        out[OUT / f"{_name(env_id)}.md"] = card(env_id)
    return out


def main(argv: list[str] | None = None) -> int:
    """Write the cards (or, with ``--check``, compare them); the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if a committed card differs from the generated one")
    args = parser.parse_args(argv)
    stale = []
    for path, text in pages().items():
        if args.check:
            if not path.exists() or path.read_text() != text:
                stale.append(path.name)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
    if stale:
        print(f"stale env cards: {', '.join(stale)}; run `python docs/gen_env_cards.py`", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
