#!/usr/bin/env python3
"""Tests of scripts/compare_results.py on small output folders made here:
what it reports, and its exit status, for identical folders, moved numbers
(CSV and report.json), text changes, missing files and bad arguments."""

import contextlib
import io
import json
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))
import compare_results  # noqa: E402

FIG = "sigma,rmse,label\n1e-05,2.5,a\n1e-04,0.125,b\n"
REPORT = {"claims": [{"id": "fig3.rmse.1e-05", "measured": 3.0e-05, "paper": 1.09e-05},
                     {"id": "fig4.k0.9.first_below_1pct", "measured": 12, "paper": 12}]}
REPORT_MD = "# Report\n\nngrc 0.1.0 (b7bb013785a7). Settings of every experiment: `run.json`.\n"


def write(folder, name, text):
    with open(os.path.join(folder, name), "w", encoding="utf-8") as f:
        f.write(text)


def make_folder(root, name, fig=FIG, report=None, report_md=REPORT_MD, run=None):
    folder = os.path.join(root, name)
    os.makedirs(folder)
    write(folder, "fig3.csv", fig)
    write(folder, "report.json", json.dumps(report if report is not None else REPORT))
    write(folder, "report.md", report_md)
    write(folder, "run.json", json.dumps(run or {"command_line": f"ngrc reproduce --out {name}"}))
    return folder


def compare(*args):
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        try:
            status = compare_results.main(list(args))
        except SystemExit as e:  # argparse's errors
            status = e.code
    return status, out.getvalue()


class CompareResults(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.root = self.tmp.name
        self.old = make_folder(self.root, "old")

    def tearDown(self):
        self.tmp.cleanup()

    def test_identical_folders_exit_0(self):
        new = make_folder(self.root, "new")
        status, out = compare(self.old, new)
        self.assertEqual(status, 0, out)
        # run.json differs (its command line) but is skipped.
        self.assertIn("3 of 3 files identical", out)

    def test_version_line_of_report_md_is_run_metadata(self):
        other = REPORT_MD.replace("b7bb013785a7", "456f3279b7f0")
        new = make_folder(self.root, "new", report_md=other)
        self.assertEqual(compare(self.old, new)[0], 0)
        status, out = compare(self.old, new, "--all")
        self.assertEqual(status, 1)
        self.assertIn("report.md: differs", out)
        self.assertIn("line 3:", out)
        self.assertIn("run.json: differs", out)

    def test_moved_csv_number_names_column_line_and_relative_difference(self):
        new = make_folder(self.root, "new", fig=FIG.replace("0.125", "0.1250001"))
        status, out = compare(self.old, new)
        self.assertEqual(status, 1)
        self.assertIn("fig3.csv: differs", out)
        # |0.1250001 - 0.125| / 0.1250001 = 7.99999e-07
        self.assertIn("rmse: max relative difference 8e-07 at line 3 (0.125 -> 0.1250001)", out)
        self.assertIn("2 of 3 files identical", out)

    def test_largest_difference_of_a_column_is_reported(self):
        fig = FIG.replace("2.5", "2.5000025").replace("0.125", "0.1250001")
        new = make_folder(self.root, "new", fig=fig)
        status, out = compare(self.old, new)
        self.assertEqual(status, 1)
        self.assertIn("rmse: max relative difference 1e-06 at line 2", out)
        self.assertNotIn("at line 3", out)

    def test_tolerance_accepts_small_differences_and_refuses_larger_ones(self):
        new = make_folder(self.root, "new", fig=FIG.replace("0.125", "0.1250001"))
        status, out = compare(self.old, new, "--tolerance", "1e-6")
        self.assertEqual(status, 0, out)
        self.assertIn("within --tolerance 1e-06", out)
        self.assertEqual(compare(self.old, new, "--tolerance", "1e-7")[0], 1)

    def test_text_cell_change_is_never_within_tolerance(self):
        new = make_folder(self.root, "new", fig=FIG.replace(",b\n", ",c\n"))
        status, out = compare(self.old, new, "--tolerance", "1")
        self.assertEqual(status, 1)
        self.assertIn("line 3, label: 'b' before, 'c' after", out)

    def test_row_count_and_header_changes_are_reported(self):
        new = make_folder(self.root, "new", fig=FIG + "1e-03,0.5,c\n")
        status, out = compare(self.old, new)
        self.assertEqual(status, 1)
        self.assertIn("2 rows before, 3 after", out)
        other = make_folder(self.root, "other", fig=FIG.replace("rmse", "nrmse"))
        self.assertIn("header differs", compare(self.old, other)[1])

    def test_claims_are_matched_by_id_in_any_order(self):
        swapped = {"claims": list(reversed(REPORT["claims"]))}
        new = make_folder(self.root, "new", report=swapped)
        status, out = compare(self.old, new)
        self.assertEqual(status, 0, out)
        self.assertIn("report.json: differs in formatting or order only", out)
        moved = json.loads(json.dumps(REPORT))
        moved["claims"][0]["measured"] = 3.3e-05
        other = make_folder(self.root, "other", report=moved)
        status, out = compare(self.old, other)
        self.assertEqual(status, 1)
        self.assertIn("claims[fig3.rmse.1e-05].measured: max relative difference 0.0909", out)

    def test_claims_with_a_repeated_id_are_compared_by_position(self):
        # Matching by id would keep one of the two and hide the other.
        twice = {"claims": [{"id": "a", "measured": 1.0}, {"id": "a", "measured": 2.0}]}
        old = make_folder(self.root, "twice_old", report=twice)
        moved = {"claims": [{"id": "a", "measured": 1.0}, {"id": "a", "measured": 2.5}]}
        new = make_folder(self.root, "twice_new", report=moved)
        status, out = compare(old, new)
        self.assertEqual(status, 1)
        self.assertIn("claims[].measured: max relative difference 0.2 at claims[1].measured", out)

    def test_missing_claim_and_missing_file_are_reported(self):
        fewer = {"claims": REPORT["claims"][:1]}
        new = make_folder(self.root, "new", report=fewer)
        os.remove(os.path.join(new, "report.md"))
        status, out = compare(self.old, new)
        self.assertEqual(status, 1)
        self.assertIn("claims[fig4.k0.9.first_below_1pct]: only before", out)
        self.assertIn(f"report.md: only in {self.old}", out)

    def test_infinity_against_a_number_is_an_infinite_difference(self):
        new = make_folder(self.root, "new", fig=FIG.replace("2.5", "inf"))
        status, out = compare(self.old, new, "--tolerance", "0.5")
        self.assertEqual(status, 1)
        self.assertIn("rmse: max relative difference inf at line 2 (2.5 -> inf)", out)
        same = make_folder(self.root, "same", fig=FIG.replace("2.5", "nan"))
        again = make_folder(self.root, "again", fig=FIG.replace("2.5", "nan"))
        self.assertEqual(compare(same, again)[0], 0)

    def test_a_folder_that_does_not_exist_exits_2_naming_it(self):
        missing = os.path.join(self.root, "nowhere")
        status, out = compare(self.old, missing)
        self.assertEqual(status, 2)
        self.assertIn(f"'{missing}' is not a folder", out)

    def test_negative_tolerance_is_a_usage_error(self):
        new = make_folder(self.root, "new")
        status, out = compare(self.old, new, "--tolerance", "-1")
        self.assertEqual(status, 2)
        self.assertIn("--tolerance must be a finite number >= 0, got -1", out)


if __name__ == "__main__":
    unittest.main()
