# `cmake --install` puts a working package where that Python looks under the prefix (lib/python3.X/dist-packages).
import os
import shutil
import subprocess
import sys

import pytest

from conftest import MODEL_RGB, SOURCE

BUILD = os.environ.get("GRASP_BUILD_DIR", str(SOURCE / "build"))


def test_cmake_install_gives_an_importable_package(tmp_path):
    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.skip("no cmake on PATH")
    r = subprocess.run([cmake, "--install", BUILD, "--prefix", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    site = tmp_path / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "dist-packages"
    assert (site / "ginnet" / "__init__.py").is_file() and (site / "ginnet" / "_ginnet.pyi").is_file()
    code = f"import ginnet; print(ginnet.__file__); print(ginnet.load({str(MODEL_RGB)!r}).arch)"
    env = dict(os.environ, PYTHONPATH=str(site))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [str(site / "ginnet" / "__init__.py"), "rginnet"]


def test_the_extension_links_only_the_libraries_its_code_uses():
    """KDL (ik-bench), libonnx / protobuf (ONNX export) and CHOLMOD (the colorization depth fill) are the CLI's, not
    the module's: none of them is needed to import ginnet (the grasp binary, which uses all four, needs them)."""
    ldd = shutil.which("ldd")
    if ldd is None:
        pytest.skip("no ldd on PATH")
    import ginnet
    heavy = ("liborocos-kdl", "libonnx", "libprotobuf", "libcholmod")
    module = subprocess.run([ldd, ginnet._ginnet.__file__], capture_output=True, text=True, check=True).stdout
    assert [lib for lib in heavy if lib in module] == []
    from conftest import GRASP
    cli = subprocess.run([ldd, GRASP], capture_output=True, text=True, check=True).stdout
    assert [lib for lib in heavy if lib in cli] == list(heavy)
