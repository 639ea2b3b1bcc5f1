// rmplan: reflected-mass-aware motion planning as an OMPL plugin. Everything in one include.
#pragma once

#include "rmplan/ClikSolver.hpp"
#include "rmplan/ClikStateSampler.hpp"
#include "rmplan/JointStateSpace.hpp"
#include "rmplan/RRTstarRM.hpp"
#include "rmplan/ReflectedMassObjective.hpp"
#include "rmplan/Robot.hpp"
#include "rmplan/SafeTimeObjective.hpp"
#include "rmplan/Scene.hpp"
#include "rmplan/TipPoseGoal.hpp"
#include "rmplan/TipPositionGoal.hpp"
