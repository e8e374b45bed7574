"""What a worker computes on, for its row in the workers table: which job queues it consumes
(backend/queue.py) and the device with its memory."""

import os


def consumed_queues(configured: list[str] | None) -> list[str]:
    """The configured queues; unset, the gpu queue too where torch sees a CUDA device."""
    if configured:
        return list(dict.fromkeys(configured))
    import torch

    return ["cpu", "gpu"] if torch.cuda.is_available() else ["cpu"]


def describe(queues: list[str]) -> tuple[str, int]:
    """(device, memory in bytes): a gpu worker's CUDA device and its memory, else the CPU
    and the machine's memory. Only a gpu worker imports torch for it."""
    if "gpu" in queues:
        import torch

        if torch.cuda.is_available():
            props = torch.cuda.get_device_properties(0)
            return f"cuda: {props.name}", int(props.total_memory)
        return "cuda: none visible", 0
    cores = len(os.sched_getaffinity(0))
    return f"cpu: {cores} cores", os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
