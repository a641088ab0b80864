"""Screenshot of a recording in the real Rerun viewer, headless (how docs/figures/rerun_replay.png
was made).

    apt-get install -y mesa-vulkan-drivers libvulkan1 imagemagick   # software Vulkan (lavapipe)
    auv-mj run case1 --out /tmp/shot_run --force
    python docs/rerun_screenshot.py /tmp/shot_run/recording.rrd /tmp/shot.png 628
    convert /tmp/shot.png -crop 1600x963+0+37 +repage -resize 1400x docs/figures/rerun_replay.png

The viewer runs with ``--headless`` on loopback, with its config and data folders in a
temporary directory and analytics disabled there, and is driven by Rerun's ViewerClient to
the requested time before the screenshot. The X11 window path renders black under Xvfb with
lavapipe, and the GL renderer lacks R32Float, hence this route.
"""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import tempfile
import time

import rerun_cli
from rerun.experimental import ViewerClient

PORT = 9877


def main(rrd: str, out: str, t: float) -> None:
    home = tempfile.mkdtemp(prefix="rrhome")
    env = dict(
        os.environ,
        XDG_CONFIG_HOME=f"{home}/config",
        XDG_DATA_HOME=f"{home}/data",
        XDG_CACHE_HOME=f"{home}/cache",
        WGPU_BACKEND="vulkan",
    )
    env.pop("DISPLAY", None)
    exe = str(pathlib.Path(rerun_cli.__file__).parent / "rerun")
    subprocess.run([exe, "analytics", "disable"], env=env, capture_output=True, check=False)
    viewer = subprocess.Popen(
        [exe, "--headless", "--hide-welcome-screen", "--renderer", "vulkan",
         "--window-size", "1600x1000", "--port", str(PORT), rrd],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        client = None
        for _ in range(60):
            try:
                client = ViewerClient.connect(f"rerun+http://127.0.0.1:{PORT}/proxy")
                if client.get_state().active_recording:
                    break
            except Exception:  # not up yet
                pass
            time.sleep(1.0)
        if client is None:
            raise SystemExit("the headless viewer did not come up")
        time.sleep(5.0)  # let it load and lay out
        client.set_time("sim_time", duration=t, play_state="paused")
        time.sleep(3.0)
        client.save_screenshot(os.path.abspath(out))
    finally:
        viewer.terminate()
        viewer.wait(10)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], float(sys.argv[3]) if len(sys.argv) > 3 else 600.0)
