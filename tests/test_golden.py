"""The committed C of the presets is what the generator emits now, byte for byte."""

import subprocess
import sys
from pathlib import Path

import appell
from appell.models import model_id, module_name

ROOT = Path(__file__).resolve().parents[1]


def test_generated_presets_match_the_generator():
    from appell.codegen.regenerate import compare

    problems = compare(ROOT)
    assert not problems, "generated/ is stale; run `python -m appell.codegen.regenerate`:\n" + "\n".join(problems)


def test_emission_is_identical_under_another_hash_seed():

    spec_path = ROOT / "examples" / "two_link_rp.toml"
    code = (
        "import sys, hashlib; from appell.spec import Spec; from appell.models import generate_sources;"
        f"files, _ = generate_sources(Spec.from_toml({str(spec_path)!r}), jacobian=True);"
        "print(hashlib.sha256(''.join(files[k] for k in sorted(files)).encode()).hexdigest())"
    )
    digests = {
        subprocess.run([sys.executable, "-c", code], env={"PYTHONHASHSEED": seed, "PATH": ""}, capture_output=True,
                       text=True, check=True).stdout.strip()
        for seed in ("1", "2")
    }
    assert len(digests) == 1


def test_generated_header_is_stamped():
    spec = appell.Spec.from_toml(ROOT / "examples" / "two_link_rp.toml")
    name = module_name(spec, jacobian=True)  # presets carry the analytic derivatives
    header = (ROOT / "generated" / name / f"{name}.h").read_text()
    assert "Do not edit" in header
    assert f"appell {appell.__version__}" in header
    assert "spec hash (topology)" in header
    for fn in ("rhs_terms", "inverse_dynamics", "rhs", "energy", "points", "id_jacobian", "jacobian"):  # op counts per emitted function
        assert f" *   {fn} " in header
    assert "mass_matrix and forcing call rhs_terms" in header
    # the model id sits in the JSON metadata of the C table; the installed preset carries it
    from appell.extensions import load_preset

    assert load_preset(name).MODEL_ID == model_id(spec, jacobian=True)
