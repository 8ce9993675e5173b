"""Screenshot of sumo-gui replaying a run (needs an X server; headless: Debian's xvfb).

    xvfb-run -a -s "-screen 0 1400x1000x24" python tools/screenshot.py RUN_DIR --time 40 --png docs/replay.png
"""
from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import sumolib
import sumolib.net


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--time", type=float, default=40.0, help="simulation time of the snapshot [s]")
    ap.add_argument("--png", type=Path, default=Path("replay.png"))
    ap.add_argument("--zoom", type=float, default=260.0)
    args = ap.parse_args()
    net = sumolib.net.readNet(str(args.run_dir / "net.net.xml"))
    (x0, y0), (x1, y1) = net.getBBoxXY()
    with tempfile.TemporaryDirectory() as tmp:
        settings = Path(tmp) / "shot.settings.xml"
        settings.write_text(
            "<viewsettings>\n"
            '  <scheme name="ncl_sumo"><vehicles vehicleMode="0" vehicleQuality="2" vehicleName_show="1"'
            ' vehicleName_size="40.00"/></scheme>\n'
            f'  <viewport zoom="{args.zoom}" x="{(x0 + x1) / 2}" y="{(y0 + y1) / 2}"/>\n'
            '  <delay value="0"/>\n'
            f'  <snapshot file="{args.png.resolve()}" time="{args.time}"/>\n'
            "</viewsettings>\n")
        subprocess.run([sumolib.checkBinary("sumo-gui"), "-c", str(args.run_dir / "replay.sumocfg"), "--gui-settings-file",
                        str(settings), "--window-size", "1000,800", "--start", "--quit-on-end", "--end", str(args.time + 1)],
                       check=True, capture_output=True)
    print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
