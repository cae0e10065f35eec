"""Every bad input ends with one `stardag: error: ...` line naming what is wrong, a non-zero
exit, and no snapshot under a final name.  Usage: bad_input.py CASE"""
import os
import resource
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

from harness import STARDAG, check, cleanup, gadget_from_hdf5, make_ic, run, workdir, write

GOOD = """ics: {{file: {ic}}}
time: {{end: 0.1}}
gravity: {{enabled: false}}
hydro: {{enabled: false}}
output: {{directory: out}}
"""


def good_ic(cwd):
    return make_ic(cwd, "uniform", "ic.hdf5", "n=4")


def config(cwd, text):
    return write(Path(cwd) / "run.yaml", text)


def run_bounded(args, cwd, seconds=30, address_space=4 << 30):
    """Runs stardag with bounded time and memory, so that input the code once read or stored
    without end fails its test rather than hanging it or exhausting the machine."""
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (address_space, address_space))
    try:
        proc = subprocess.run([STARDAG, *map(str, args)], cwd=cwd, capture_output=True, text=True,
                              timeout=seconds, preexec_fn=limit)
    except subprocess.TimeoutExpired:
        check(False, f"stardag {' '.join(map(str, args))} did not end within {seconds} s")
    return proc.returncode, proc.stdout, proc.stderr


def expect_error(cwd, args, *fragments, bounded=False, seconds=30):
    code, out, err = run_bounded(args, cwd, seconds) if bounded else run(args, cwd)
    lines = [l for l in err.splitlines() if l.strip()]
    errors = [l for l in lines if l.startswith("stardag: error: ")]
    check(code != 0, f"exit code 0 for bad input; stderr: {err}")
    check(len(errors) == 1, f"expected exactly one 'stardag: error:' line, got: {err!r}")
    for fragment in fragments:
        check(fragment in errors[0], f"error line lacks {fragment!r}: {errors[0]}")
    check("Segmentation" not in err and "terminate called" not in err, f"crash: {err}")
    snapshots = list(Path(cwd).glob("out/snapshot_*.hdf5"))
    check(not snapshots, f"a snapshot was left under its final name: {snapshots}")
    print("ok:", errors[0])


def ic_run(cwd, ic_name, *fragments, extra=""):
    cfg = config(cwd, GOOD.format(ic=ic_name) + extra)
    expect_error(cwd, ["run", cfg], *fragments)


def modified_ic(cwd, edit):
    ic = good_ic(cwd)
    with h5py.File(ic, "r+") as f:
        edit(f)
    return ic


def case_missing_config(cwd):
    expect_error(cwd, ["run", "nowhere.yaml"], "nowhere.yaml")


def case_unreadable_config(cwd):
    d = Path(cwd) / "adir.yaml"
    d.mkdir()
    expect_error(cwd, ["run", d], "adir.yaml")


def case_config_is_device(cwd):
    # Reading /dev/zero never ends: the config must be refused before it is read.
    expect_error(cwd, ["run", "/dev/zero"], "/dev/zero", "not a regular file", bounded=True)


def case_config_is_fifo(cwd):
    # Opening a FIFO with no writer blocks: it must be refused without waiting.
    os.mkfifo(Path(cwd) / "fifo.yaml")
    expect_error(cwd, ["run", "fifo.yaml"], "fifo.yaml", "not a regular file", bounded=True)


def case_config_too_large(cwd):
    good_ic(cwd)
    text = GOOD.format(ic="ic.hdf5") + "#" + "x" * (16 << 20) + "\n"
    expect_error(cwd, ["run", config(cwd, text)], "run.yaml", "larger than 16 MiB", bounded=True)


def case_malformed_yaml(cwd):
    expect_error(cwd, ["run", config(cwd, "time: {end: [1, 2\n")], "run.yaml", "malformed YAML")


def case_unknown_key(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5").replace("hydro: {enabled: false}",
                                                       "hydro: {enabled: false, neighbors: 40}"))
    expect_error(cwd, ["run", cfg], "run.yaml", "hydro.neighbors", "hydro.neighbours")


def case_unknown_section(cwd):
    good_ic(cwd)
    ic_run(cwd, "ic.hdf5", "run.yaml", "unknown key 'hydrro.gamma'", extra="hydrro: {gamma: 1.4}\n")


def case_duplicate_key(cwd):
    # Flow style: both entries on one line, told apart by their columns.
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5").replace("gravity: {enabled: false}",
                                                       "gravity: {enabled: false, enabled: true}"))
    expect_error(cwd, ["run", cfg], "run.yaml: duplicate key 'gravity.enabled' at line 3, column 27",
                 "(first given at line 3, column 11)")


def case_duplicate_block_key(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5").replace("time: {end: 0.1}\n",
                                                       "time:\n  end: 0.1\n  end: 0.2\n"))
    expect_error(cwd, ["run", cfg], "run.yaml: duplicate key 'time.end' at line 4, column 3",
                 "(first given at line 3, column 3)")


def case_duplicate_section(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5") + "time:\n  max_step: 0.01\n")
    expect_error(cwd, ["run", cfg], "run.yaml: duplicate section 'time' at line 6, column 1",
                 "(first given at line 2, column 1)")


def case_section_not_a_name(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5") + "[a, b]: {c: 1}\n")
    expect_error(cwd, ["run", cfg], "run.yaml: a section name at line 6", "is not a name")


def case_wrong_type(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5").replace("end: 0.1", "end: later"))
    expect_error(cwd, ["run", cfg], "run.yaml", "time.end", "later")


def case_out_of_range_negative_end(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5").replace("end: 0.1", "end: -1"))
    expect_error(cwd, ["run", cfg], "time.end", "-1", "out of range")


def case_end_before_begin(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5") + "")
    expect_error(cwd, ["run", cfg, "--set", "time.begin=0.5"], "time.end", "time.begin")


def case_zero_threads(cwd):
    good_ic(cwd)
    expect_error(cwd, ["run", config(cwd, GOOD.format(ic="ic.hdf5")), "--threads", "0"],
                 "--threads")


def case_bad_set_syntax(cwd):
    good_ic(cwd)
    expect_error(cwd, ["run", config(cwd, GOOD.format(ic="ic.hdf5")), "--set", "time.end"],
                 "SECTION.KEY=VALUE")


def case_bad_choice(cwd):
    good_ic(cwd)
    expect_error(cwd, ["run", config(cwd, GOOD.format(ic="ic.hdf5")), "--set",
                       "gravity.opening=sideways"], "gravity.opening", "sideways")


def case_missing_ic_file(cwd):
    ic_run(cwd, "absent.hdf5", "absent.hdf5")


def case_relative_ic_file(cwd):
    # A relative ics.file is found from the working directory, not from the config's: an IC
    # beside a config in sub/ is not found from the directory above, and the error says where
    # the code looked.
    sub = Path(cwd) / "sub"
    sub.mkdir()
    make_ic(sub, "uniform", "ic.hdf5", "n=4")
    cfg = write(sub / "run.yaml", GOOD.format(ic="ic.hdf5"))
    here = os.path.realpath(cwd)
    expect_error(cwd, ["run", "sub/run.yaml"],
                 f"sub/run.yaml: ics.file = ic.hdf5: cannot open {here}/ic.hdf5 (relative to the "
                 f"working directory {here}): No such file or directory")
    check(cfg.exists(), "the config went missing")


def case_ic_file_is_directory(cwd):
    Path(cwd, "icdir").mkdir()
    ic_run(cwd, "icdir", "run.yaml: ics.file = icdir: cannot open", "/icdir (relative to the "
           "working directory", "it is a directory")


def case_absolute_ic_file(cwd):
    absent = Path(os.path.realpath(cwd)) / "absent.hdf5"
    ic_run(cwd, absent, f"run.yaml: ics.file = {absent}: cannot open {absent}: No such file")


def case_garbage_hdf5(cwd):
    Path(cwd, "garbage.hdf5").write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 8)
    ic_run(cwd, "garbage.hdf5", "garbage.hdf5")


def case_truncated_hdf5(cwd):
    ic = good_ic(cwd)
    data = ic.read_bytes()
    Path(cwd, "cut.hdf5").write_bytes(data[: len(data) // 2])
    ic_run(cwd, "cut.hdf5", "cut.hdf5")


def case_missing_dataset(cwd):
    modified_ic(cwd, lambda f: f["PartType0"].__delitem__("InternalEnergy"))
    ic_run(cwd, "ic.hdf5", "ic.hdf5", "InternalEnergy")


def _poison(value):
    def edit(f):
        u = f["PartType0/InternalEnergy"][...]
        u[3] = value
        f["PartType0/InternalEnergy"][...] = u
    return edit


def case_nan_in_ic(cwd):
    modified_ic(cwd, _poison(np.nan))
    ic_run(cwd, "ic.hdf5", "ic.hdf5", "InternalEnergy")


def case_infinite_in_ic(cwd):
    def edit(f):
        x = f["PartType0/Coordinates"][...]
        x[5, 1] = np.inf
        f["PartType0/Coordinates"][...] = x
    modified_ic(cwd, edit)
    ic_run(cwd, "ic.hdf5", "ic.hdf5", "Coordinates")


def case_count_mismatch_hdf5(cwd):
    def edit(f):
        n = f["Header"].attrs["NumPart_ThisFile"].copy()
        n[0] += 1
        f["Header"].attrs["NumPart_ThisFile"] = n
    modified_ic(cwd, edit)
    ic_run(cwd, "ic.hdf5", "ic.hdf5", "NumPart")


def case_gadget_bad_marker(cwd):
    gadget_from_hdf5(good_ic(cwd), Path(cwd, "ic.gadget"), "--corrupt-marker", "VEL")
    ic_run(cwd, "ic.gadget", "ic.gadget", "VEL", "marker")


def case_gadget_truncated(cwd):
    gadget_from_hdf5(good_ic(cwd), Path(cwd, "ic.gadget"), "--truncate", "100")
    ic_run(cwd, "ic.gadget", "ic.gadget", "truncated")


def case_gadget_count_mismatch(cwd):
    gadget_from_hdf5(good_ic(cwd), Path(cwd, "ic.gadget"), "--count-mismatch")
    ic_run(cwd, "ic.gadget", "ic.gadget")


def case_gadget_huge_count(cwd):
    # A header claiming 2^31 - 1 gas particles (npart[0] and npartTotal[0]) in a small file
    # must be refused from the block sizes, before anything is allocated for them.
    ic = gadget_from_hdf5(good_ic(cwd), Path(cwd, "ic.gadget"))
    data = bytearray(ic.read_bytes())
    for offset in (4, 4 + 96):  # after the 4-byte record marker: npart[0], npartTotal[0]
        data[offset:offset + 4] = (2**31 - 1).to_bytes(4, "little")
    ic.write_bytes(bytes(data))
    ic_run(cwd, "ic.gadget", "ic.gadget", "block POS", "2147483647")


def case_missing_end_time(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5").replace("time: {end: 0.1}\n", ""))
    expect_error(cwd, ["run", cfg], "time.end", "required")


def case_missing_softening(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5").replace("gravity: {enabled: false}\n", ""))
    expect_error(cwd, ["run", cfg], "gravity.softening", "required")


def case_nonpositive_softening(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5").replace("gravity: {enabled: false}",
                                                       "gravity: {softening: 0}"))
    expect_error(cwd, ["run", cfg], "gravity.softening", "out of range")


def case_tolerance_out_of_range(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5").replace("gravity: {enabled: false}",
                                                       "gravity: {softening: 0.1, tolerance: -0.5}"))
    expect_error(cwd, ["run", cfg], "gravity.tolerance", "out of range")


def case_gravity_in_rectangular_box(cwd):
    make_ic(cwd, "uniform", "ic.hdf5", "n=4", "species=dark_matter")
    cfg = config(cwd, GOOD.format(ic="ic.hdf5").replace("gravity: {enabled: false}",
                                                       "gravity: {softening: 0.1}"))
    expect_error(cwd, ["run", cfg, "--set", "ics.box_size=[1, 1, 2]"], "ics.box_size", "cubic")


def case_periodic_without_box(cwd):
    modified_ic(cwd, lambda f: f["Header"].attrs.__setitem__("BoxSize", 0.0))
    ic_run(cwd, "ic.hdf5", "ics.box_size")


def case_output_time_outside(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5"))
    expect_error(cwd, ["run", cfg, "--set", "output.times=[0.05, 7]"], "output.times", "7")


def case_output_first_without_interval(cwd):
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5"))
    expect_error(cwd, ["run", cfg, "--set", "output.first=0.05"], "output.first",
                 "output.interval")


def case_output_interval_below_tick(cwd):
    # The series once grew in memory without end; like time.max_step it is bounded by a tick.
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5"))
    expect_error(cwd, ["run", cfg, "--set", "output.interval=1e-300"],
                 "run.yaml: output.interval = 1e-300", "shorter than one tick", bounded=True)


def case_output_interval_too_many(cwd):
    # 10^7 snapshots of a 0.1 long run: above the most a run may write.
    good_ic(cwd)
    cfg = config(cwd, GOOD.format(ic="ic.hdf5"))
    expect_error(cwd, ["run", cfg, "--set", "output.interval=1e-8"],
                 "run.yaml: output.interval = 1e-8", "snapshots", "1000000", bounded=True)


def case_output_times_too_many(cwd):
    # A list long enough to exceed the bound takes yaml-cpp some seconds to parse.
    good_ic(cwd)
    times = ",".join(f"{0.1 * (i + 1) / 1000001:.10g}" for i in range(1000001))
    cfg = config(cwd, GOOD.format(ic="ic.hdf5").replace("{directory: out}",
                                                       f"{{directory: out, times: [{times}]}}"))
    expect_error(cwd, ["run", cfg], "run.yaml: output.times", "1000002 snapshots", "1000000",
                 bounded=True, seconds=120)


def case_unknown_problem(cwd):
    expect_error(cwd, ["ic", "sedovv", "-o", "x.hdf5"], "sedovv", "sedov")


def case_unknown_generator_parameter(cwd):
    expect_error(cwd, ["ic", "sedov", "--set", "resolutoin=4", "-o", "x.hdf5"], "resolutoin")


# SPH: a lattice of 8^3 gas particles in the periodic unit box, with hydro on.
SPH = """hydro: {{enabled: true{extra}}}
"""


def sph_run(cwd, edit, *fragments, hydro=""):
    ic = make_ic(cwd, "uniform", "ic.hdf5", "n=8")
    if edit:
        with h5py.File(ic, "r+") as f:
            edit(f)
    text = GOOD.format(ic="ic.hdf5").replace("hydro: {enabled: false}\n", "")
    cfg = config(cwd, text + SPH.format(extra=hydro))
    expect_error(cwd, ["run", cfg], *fragments)


def _set_gas(name, index, value):
    def edit(f):
        data = f["PartType0/" + name][...]
        data[index] = value
        f["PartType0/" + name][...] = data
    return edit


def case_gamma_not_above_one(cwd):
    sph_run(cwd, None, "hydro.gamma", hydro=", gamma: 1.0")


def case_nonpositive_neighbours(cwd):
    sph_run(cwd, None, "hydro.neighbours", hydro=", neighbours: 0")


def case_negative_internal_energy(cwd):
    sph_run(cwd, _set_gas("InternalEnergy", 7, -1.0), "InternalEnergy", "negative", "ID 8")


def case_negative_density(cwd):
    sph_run(cwd, _set_gas("Density", 5, -2.0), "gas particle", "negative Density")


def case_zero_mass_gas(cwd):
    def edit(f):
        if "Masses" in f["PartType0"]:
            _set_gas("Masses", 3, 0.0)(f)
        else:  # masses from the MassTable: write the column
            n = f["PartType0/ParticleIDs"].shape[0]
            m = np.full(n, f["Header"].attrs["MassTable"][0])
            m[3] = 0.0
            f["PartType0"].create_dataset("Masses", data=m)
    sph_run(cwd, edit, "Masses", "non-positive", "ID 4")


def case_smoothing_length_cannot_converge(cwd):
    # 512 particles cannot give each 600 neighbours inside half the periodic box.
    sph_run(cwd, None, "gas particle", "smoothing length", hydro=", neighbours: 600")


def case_ids_too_large_for_births(cwd):
    # With a module that spawns (the example module), every IC ID must be below 2^40.
    def edit(f):
        ids = f["PartType0/ParticleIDs"][...].astype(np.uint64)
        ids[3] = np.uint64(2**40)
        del f["PartType0/ParticleIDs"]
        f["PartType0/ParticleIDs"] = ids
    modified_ic(cwd, edit)
    ic_run(cwd, "ic.hdf5", "file ic.hdf5", "ParticleIDs must be below 2^40 = 1099511627776",
           "ID 1099511627776", extra="example_spawning: {enabled: true}\n")


if __name__ == "__main__":
    name = sys.argv[1]
    cwd = workdir(name)
    globals()["case_" + name](cwd)
    cleanup(cwd)
