"""The two sensor profiles side by side: CPU time per frame and per grasp (prints figures).

    python benchmarks/bench_profiles.py [--repeat 3] [--objects 1 3 7] [--course-pad]

Budget: a ``tac3d`` frame costs at most twice an ``ideal`` one, one grasp
with the sensor <= 0.3 s, the paper-scale demonstration set <= 90 s on 2 workers.  Printed, per
profile: the sensor alone per frame (``TactileSensor.sense_contact`` on a contact computed once,
and ``sense`` from a world state), a whole ``run_episode`` of the demonstration law, and the
ratio tac3d / ideal.  Times are the best CPU time of ``--repeat`` runs (``time.process_time``), the
figure that does not depend on the neighbours of a shared machine.  ``tac3d`` is on the gel
measured on the vendor's recordings (6 mm, 0.40 MPa, contact at 0.010 N); ``--course-pad`` adds the
same sensor on the course's 2 mm pad (``sim.profiles.TAC3D_2MM``).
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from bench_episode import best   # best CPU time of a few runs (benchmarks/ is on sys.path when run)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--objects", type=int, nargs="*", default=[1, 3, 7])
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--course-pad", action="store_true", help="also the tac3d sensor on the 2 mm pad (TAC3D_2MM)")
    args = parser.parse_args(argv)

    from gentlegrasp_min.control import DemoController
    from gentlegrasp_min.objects import get_object
    from gentlegrasp_min.sim import run_episode
    from gentlegrasp_min.sim.profiles import TAC3D_2MM
    from gentlegrasp_min.sim.sensor import TactileSensor

    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.2f}")
    sensors = {name: TactileSensor(profile=name) for name in ("ideal", "tac3d")}
    if args.course_pad:
        sensors[TAC3D_2MM.name] = TactileSensor(profile=TAC3D_2MM)
    per_frame, per_episode = {}, {}
    for name, sensor in sensors.items():
        frame_t, ep_t = [], []
        for oid in args.objects:
            obj = get_object(oid)
            contact = sensor.contact(obj, 2.0, 0.5)

            def frames():
                sensor.reset(0, frames=args.frames)
                for _ in range(args.frames):
                    sensor.sense_contact(contact)

            frame_t.append(best(frames, args.repeat) / args.frames)
            ep_t.append(best(lambda: run_episode(obj, DemoController(), sensor=sensor, seed=1), args.repeat))
        per_frame[name], per_episode[name] = float(np.mean(frame_t)), float(np.mean(ep_t))
        print(f"{name:>9}: sensor {per_frame[name] * 1e3:.3f} ms per frame, one demonstration grasp "
              f"{per_episode[name]:.3f} s (objects {args.objects})")
    for name in [n for n in sensors if n != "ideal"]:
        print(f"{name} / ideal: {per_frame[name] / per_frame['ideal']:.2f} per frame, "
              f"{per_episode[name] / per_episode['ideal']:.2f} per grasp (budget: 2 per frame)")


if __name__ == "__main__":
    main()
