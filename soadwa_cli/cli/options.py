"""The help texts of the options that several commands share."""

# run, ablate, sweep and reproduce
TRIALS_HELP = "Trials per scenario (overrides the config)."
WORKERS_HELP = "Worker processes (default: all cores); the results are the same for any number."
SEED_HELP = "Base seed (overrides the config)."
OUT_HELP = ("Results folder (default: results/<config name>). Must be missing or empty; one holding finished "
            "results is replaced only with --force.")
FORCE_HELP = ("Replace a results folder that holds finished results, even one with files soadwa did not write "
              "(those files are kept).")
RESUME_HELP = "Continue an interrupted run to the same folder from its checkpoint (same config, trials, seed)."
JSON_HELP = "Print a JSON summary on stdout (progress and notes stay on stderr)."
SET_HELP = ("Change one config key, as in the YAML (repeatable): --set dwa.weights.heading=2, "
            "--set robot.radius_m=0.22, --set 'scenarios[0].start=[1, 2]'. Validated like the file; recorded in "
            "the manifest.")
SET_SINGLE_HELP = SET_HELP.replace("recorded in the manifest.", "listed under 'settings' of --json.")
EXECUTOR_HELP = ("Where the trials run: local (a process pool of --workers) or dask (a Dask cluster; needs "
                 "pip install 'soadwa\\[cluster]').")
SCHEDULER_HELP = ("With --executor dask: the address of a running Dask scheduler (default: start a LocalCluster of "
                  "--workers processes).")

# plan, simulate and maps
MAP_HELP = ("Map file: .txt, .npy, MovingAI .map, ROS .yaml (+ its image), or a .png/.pgm image; or a bundled "
            "map name.")
CONFIG_SETTINGS_HELP = ("A config file or bundled config whose profile, robot, global_planner, dwa, simulation, "
                        "guidance and metrics sections apply.")
RESOLUTION_HELP = "Metres per cell (default: a ROS map's own, else 1)."
UNKNOWN_AS_HELP = "How a ROS map's unknown cells are planned: occupied (default) or free."
THRESHOLD_HELP = "Image maps: pixels darker than this brightness (0 black - 1 white) are occupied (default 0.5)."
PLOT_HELP = "Draw the map, the result and the outcome into this PNG file."
FRAME_HELP = ("How --start and --goal are read: cells (default: cell X,Y) or map (metres in the map's frame: the "
              "ROS origin of a ROS map, else the centre of cell (0, 0); the cell the point falls in is used).")
