"""Writes tests/data/result_keys_single_target.txt: every key path of a
single-target result.json written by rangefit before several targets per
run existed (issue 16 item 4), so that tests/it/multi_target.rs can check
that the contract was only extended (docs/FORMATS.md §4).

Usage: python3 tests/ref_result_keys.py RESULT.json > tests/data/result_keys_single_target.txt
(the result.json of `rangefit simulate --scenario tests/data/multi_target_keys.toml`
analysed with --lever-arm-m 0,0,7 --sound-speed-mps 1490). List elements are `[]`.
"""
import json
import sys


def walk(v, path, out):
    if isinstance(v, dict):
        for k, x in v.items():
            q = f"{path}.{k}" if path else k
            out.add(q)
            walk(x, q, out)
    elif isinstance(v, list):
        for x in v:
            walk(x, path + "[]", out)


def main():
    with open(sys.argv[1]) as f:
        d = json.load(f)
    out = set()
    walk(d, "", out)
    print("# key paths of a single-target result.json (tests/ref_result_keys.py)")
    for k in sorted(out):
        print(k)


if __name__ == "__main__":
    main()
