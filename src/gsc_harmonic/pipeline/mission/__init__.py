"""Full-mission streaming: planck-preset pointings, chunk by chunk, through the harmonic engine.

A mission is cut into chunks of ``mission.chunk_periods`` pointing periods, and
each chunk goes through stages that can be run alone:

pointing (:mod:`.pointing`) -> interpolate (:mod:`.interpolate`) -> bin
(:mod:`.binning`) -> write (:mod:`.writer`) -> commit (:mod:`.commit`),

driven by :func:`~.stream.stream_mission` (on one rank, or many with :mod:`.mpi`)
and, from a configuration, :func:`~.run.run_mission`; SIGINT and SIGTERM stop it
at a chunk boundary with :class:`~.interrupts.MissionInterrupted` (:mod:`.interrupts`).
The chunking and TOD layout (ring sets or time line) are :class:`~.chunking.ChunkPlan`'s; the file
``mission.h5``, its names and readers are :mod:`.layout`, specified in
``docs/file_formats.md``; ring sets and MPI are docs/conventions.md #16-17.
"""
from .binning import MissionState
from .chunking import ChunkPlan, mission_npoints
from .interrupts import MissionInterrupted
from .layout import FORMAT, MISSION_FILE, PARTIAL_FILE, expand_ring_set, read_iqu_maps, read_maps, read_signal
from .pointing import pilot_pointing, pixel_of_pointing_fast
from .run import mission_summary, run_mission
from .stream import MissionResult, stream_mission

__all__ = ["mission_npoints", "pilot_pointing", "stream_mission", "run_mission", "mission_summary",
           "MissionResult", "MissionInterrupted", "MissionState", "ChunkPlan", "expand_ring_set", "read_signal",
           "read_maps", "read_iqu_maps", "pixel_of_pointing_fast", "MISSION_FILE", "PARTIAL_FILE", "FORMAT"]
