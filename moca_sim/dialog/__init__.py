"""The oracle: question templates, and answers from the simulator's state and shortest paths; dialog
starts recorded from it for navigation episodes."""

from moca_sim.dialog.history import DialogStart, Exchange, dialog_start
from moca_sim.dialog.oracle import (
    Answer,
    AppearanceAnswer,
    DirectionAnswer,
    LocationAnswer,
    Oracle,
    UnreachableGoalError,
    YesNoAnswer,
)
from moca_sim.dialog.questions import BEARINGS, DIRECTIONS, QUESTION_TYPES, Question, object_types, questions

__all__ = ["BEARINGS", "DIRECTIONS", "QUESTION_TYPES", "Answer", "AppearanceAnswer", "DialogStart", "DirectionAnswer",
           "Exchange", "LocationAnswer", "Oracle", "Question", "UnreachableGoalError", "YesNoAnswer", "dialog_start",
           "object_types", "questions"]
