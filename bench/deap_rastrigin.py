#!/usr/bin/env python3
"""DEAP's side of bench/deap_comparison.sh: a generational GA on 8-D Rastrigin, population 200,
100 generations, evaluations through a multiprocessing pool of N processes (DEAP's documented
way to parallelise: toolbox.register("map", pool.map)). Prints one line: evaluations and the
whole run's wall time, start-up of the pool included (as gripfarm's figure includes its
workers' start-up).

Usage: deap_rastrigin.py [--workers N] [--population P] [--generations G] [--seed S]
Exit 3 when DEAP is not installed (Debian: python3-deap)."""

import argparse
import math
import multiprocessing
import random
import sys
import time

try:
    from deap import algorithms, base, creator, tools
except ImportError:
    print("deap_rastrigin.py: DEAP is not installed (Debian package python3-deap)", file=sys.stderr)
    sys.exit(3)

LOW, HIGH = -5.12, 5.12


def rastrigin(genes):
    # The same objective as gripfarm's "rastrigin" (common/objectives.cpp): 10 n + sum(x^2 - 10 cos(2 pi x)).
    return (10.0 * len(genes) + sum(x * x - 10.0 * math.cos(2.0 * math.pi * x) for x in genes),)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--population", type=int, default=200)
    parser.add_argument("--generations", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()

    start = time.monotonic()
    random.seed(args.seed)
    creator.create("FitnessMin", base.Fitness, weights=(-1.0,))
    creator.create("Individual", list, fitness=creator.FitnessMin)
    toolbox = base.Toolbox()
    toolbox.register("gene", random.uniform, LOW, HIGH)
    toolbox.register("individual", tools.initRepeat, creator.Individual, toolbox.gene, 8)
    toolbox.register("population", tools.initRepeat, list, toolbox.individual)
    toolbox.register("evaluate", rastrigin)
    toolbox.register("mate", tools.cxBlend, alpha=0.5)
    toolbox.register("mutate", tools.mutGaussian, mu=0.0, sigma=0.3, indpb=0.2)
    toolbox.register("select", tools.selTournament, tournsize=3)
    evaluations = 0
    with multiprocessing.Pool(args.workers) as pool:
        toolbox.register("map", pool.map)
        population = toolbox.population(n=args.population)
        hof = tools.HallOfFame(1)
        stats = tools.Statistics(lambda ind: ind.fitness.values)
        stats.register("min", min)
        population, log = algorithms.eaSimple(population, toolbox, cxpb=0.8, mutpb=0.2,
                                              ngen=args.generations, stats=stats,
                                              halloffame=hof, verbose=False)
        evaluations = sum(entry["nevals"] for entry in log)
    wall = time.monotonic() - start
    print(f"deap: {evaluations} evaluations in {wall:.3f} s whole process = "
          f"{evaluations / wall:.0f} evaluations/s, best {hof[0].fitness.values[0]:.6g}")


if __name__ == "__main__":
    main()
