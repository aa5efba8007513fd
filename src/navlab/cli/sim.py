"""``navlab sim``: virtual Plutos on TCP, rendered camera frames."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from navlab.cli._common import (
    JsonFlag,
    emit,
    err_console,
    run,
    say,
    stop_on_signals,
)

__all__ = ["app"]

app = typer.Typer(
    help="The simulator: virtual Plutos that speak MSP, camera frames.", no_args_is_help=True
)


@app.command("serve")
def sim_serve(
    drones: Annotated[
        int, typer.Option("--drones", min=1, max=100, help="Number of virtual drones.")
    ] = 1,
    host: Annotated[
        str, typer.Option("--host", help="Interface to bind (loopback by default).")
    ] = "127.0.0.1",
    base_port: Annotated[
        int, typer.Option("--base-port", help="Drone i listens on BASE_PORT + i.")
    ] = 2323,
    ready_file: Annotated[
        Path | None,
        typer.Option(
            "--ready-file",
            help="Write this JSON file (pid, addresses) once every port listens; removed on exit.",
        ),
    ] = None,
) -> None:
    """Serve virtual Plutos on TCP until Ctrl-C; each speaks MSP like a real one on port 23.

    Prints "listening on ..." per drone when ready, then one line per client connection
    and per drone state change (armed, airborne, landed, disarmed).
    """
    from navlab.apps import serve_simulated_drones

    stop = stop_on_signals("stopping the virtual drones")

    def ready(server: Any) -> None:
        for i, port in enumerate(server.ports):
            say("sim serve", f"drone {i} listening on tcp://{host}:{port}")
        say("sim serve", f"{drones} virtual Pluto(s), simulated in real time; Ctrl-C stops")

    run(
        lambda: serve_simulated_drones(
            drones,
            host=host,
            base_port=base_port,
            stop=stop,
            on_ready=ready,
            say=lambda message: say("sim serve", message),
            ready_file=ready_file,
        )
    )
    say("sim serve", "stopped")


@app.command("render")
def sim_render(
    config: Annotated[
        Path | None, typer.Option("--config", help="Arena YAML (default: a demo arena).")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="Image to write (PNG, JPEG...).")
    ] = Path("frame.png"),
    seed: Annotated[int, typer.Option("--seed", help="Random seed (noise, floor).")] = 0,
    camera: Annotated[int, typer.Option("--camera", help="Which camera of the arena.")] = 0,
    as_json: JsonFlag = False,
) -> None:
    """Render one frame from the virtual overhead camera and print its ground truth."""
    from navlab.apps.render import render_arena
    from navlab.config import load_arena

    def go() -> Any:
        arena = None if config is None else load_arena(config)
        return render_arena(
            arena, out=out, seed=seed, camera_index=camera, source=str(config or "demo arena")
        )

    result = run(go)
    if as_json:
        emit(result.to_json())
        return
    table = Table(
        title=f"rendered {result.camera['width']}×{result.camera['height']} → {result.image_path}"
    )
    for col in ("id", "center px", "position m", "visible"):
        table.add_column(col)
    for m in result.markers:
        u, v = m["center_px"]
        table.add_row(
            str(m["id"]),
            f"{u:.2f}, {v:.2f}",
            ", ".join(f"{x:.3f}" for x in m["position_m"]),
            str(m["visible"]),
        )
    err_console.print(table)
