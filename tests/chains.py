"""Random planar chains as robot files (measured-looking floats, axis and COM offsets), for the
tests that compare eectl with an independent computation."""


def random_chain(rng, n, plane):
    """The text of a robot file, and its joints as (type, axis, mass, length, com, inertia)."""
    types = rng.choice(["prismatic", "revolute"], size=n)
    types[-1] = "revolute"  # a tip that turns: J has full rank somewhere
    joints = []
    text = f'name = "chain"\nplane = "{plane}"\nbase = [{rng.uniform(-1, 1):.3f}, {rng.uniform(-1, 1):.3f}]\n'
    for i, kind in enumerate(types):
        axis, mass, length = (
            round(rng.uniform(-1, 1), 3),
            round(rng.uniform(0.3, 2), 3),
            round(rng.uniform(0.3, 1.5), 3),
        )
        com, inertia = round(rng.uniform(0, length), 3), round(rng.uniform(0.01, 0.3), 4)
        joints.append((kind, axis, mass, length, com, inertia))
        text += (
            f'[[joints]]\nname = "q{i + 1}"\ntype = "{kind}"\naxis = {axis}\n'
            f"link = {{ mass = {mass}, length = {length}, com = {com}, inertia = {inertia} }}\n"
        )
    return text, joints
